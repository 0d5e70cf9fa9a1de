"""Every session records the software that computed its data, and the analysis says when it differed."""

from __future__ import annotations

import json
import platform
import sqlite3
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from helpers import small_protocol, study

from analysis.load import load_study
from analysis.report import software_line
from study.tables import load_tables


def simulated_store(tmp_path: Path) -> Path:
    data = tmp_path / "data"
    study("simulate", "--protocol", str(small_protocol(tmp_path, participants=2, episodes=1)), "--data-dir", str(data),
          "--workers", "1")
    return data


def test_each_session_records_its_software_and_the_report_names_it(tmp_path: Path) -> None:
    data = simulated_store(tmp_path)
    tables = load_tables(data)
    events = tables["events"][tables["events"]["kind"] == "software"]
    assert sorted(events["session_id"]) == sorted(tables["sessions"]["id"])  # one record per session
    record = json.loads(events["detail"].iloc[0])
    assert (record["numpy"], record["torch"], record["gymnasium"], record["python"]) == (
        np.__version__, torch.__version__, gym.__version__, platform.python_version())
    loaded = load_study(data)
    assert not [w for w in loaded.warnings if "different software" in w]
    line = software_line(loaded.software)
    assert f"numpy {np.__version__}" in line and line.endswith("(2 sessions)")


def test_sessions_that_ran_with_other_software_are_named_in_the_warnings(tmp_path: Path) -> None:
    data = simulated_store(tmp_path)
    with sqlite3.connect(data / "study.db") as db:  # as if one set had been run on a machine with another NumPy
        event_id, detail = db.execute("SELECT id, detail FROM events WHERE kind = 'software' ORDER BY id").fetchone()
        db.execute("UPDATE events SET detail = ? WHERE id = ?", (json.dumps({**json.loads(detail), "numpy": "1.26.4"}),
                                                                 event_id))
    warning = next(w for w in load_study(data).warnings if "different software" in w)
    assert f"numpy 1.26.4 (1 session), {np.__version__} (1 session)" in warning
    assert "torch" not in warning  # only what differs
    assert software_line(load_study(data).software).count("(1 session)") == 2
