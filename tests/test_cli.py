"""The real `study` command against a real SQLite file in a temporary directory."""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from helpers import DEMO, ROOT, assert_same_data, small_protocol, study

from study import design
from study.protocol import load_protocol
from study.tables import load_tables


def test_a_simulated_participant_completes_demo_in_order_with_tlx(tmp_path: Path) -> None:
    data = tmp_path / "data"
    result = study("run", "--participant", "2", "--simulated", "--protocol", str(DEMO), "--data-dir", str(data))
    protocol = load_protocol(DEMO)
    order = design.assign(protocol, 2).conditions
    assert " -> ".join(order) in result.stdout.replace("\n", "")
    t = load_tables(data)
    conditions = t["conditions"][t["conditions"]["condition"] != "__practice__"]
    assert list(conditions.sort_values("position")["condition"]) == list(order)
    assert set(conditions["status"]) == {"completed"}
    episodes = t["episodes"]
    assert (episodes["practice"] == 1).sum() == protocol.episodes.practice
    designed = episodes[episodes["practice"] == 0].sort_values("episode")
    cap = protocol.episodes.max_per_condition
    for condition in order:  # to the cap, or until the simulated teacher chose to stop after an episode
        own = designed[designed["condition"] == condition]
        assert 1 <= len(own) <= cap, (condition, len(own))
        assert len(own) == cap or own["participant_stopped"].iloc[-1] == 1, (condition, len(own))
        assert (own["participant_stopped"].iloc[:-1].fillna(0) == 0).all()  # no episode after a stop
    assert sorted(t["questionnaires"]["condition"]) == sorted(order)
    # the evaluation after every episode of the learning methods, none for teleoperation
    evaluated = set(t["evaluations"]["condition"])
    assert evaluated == {"tips", "dcoach"}
    steps = t["steps"]
    assert len(steps) == episodes["length"].sum()
    tips_steps = steps[steps["condition"] == "tips"]
    assert tips_steps["feedback_0"].notna().any() and tips_steps["feedback_0"].isna().any()
    # a completed participant is not run again without --redo, and --redo keeps the old attempt
    again = study("run", "--participant", "2", "--simulated", "--protocol", str(DEMO), "--data-dir", str(data),
                  check=False)
    assert again.returncode == 2 and "--redo" in again.stderr
    study("run", "--participant", "2", "--simulated", "--protocol", str(DEMO), "--data-dir", str(data),
          "--redo", "--max-episodes", "1")
    attempts = load_tables(data)["attempts"]
    assert attempts["attempt"].tolist() == [1, 2] and set(attempts["status"]) == {"completed"}
    assert len(load_tables(data)["episodes"].query("attempt == 1")) == len(episodes)


def _kill_mid_episode(cmd: list[str], data: Path, min_position: int) -> None:
    """Start the run, wait until an episode of a later condition is running after a finished one, SIGKILL."""
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "study_cli", *cmd], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    query = ("SELECT COUNT(*) FROM episodes e JOIN conditions c ON c.participant = e.participant AND "
             "c.attempt = e.attempt AND c.condition = e.condition WHERE e.status = 'running' AND c.position >= ? "
             "AND e.episode >= 1")
    deadline = time.time() + 300
    try:
        while time.time() < deadline:
            assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read()}"
            if (data / "study.db").exists():
                try:
                    db = sqlite3.connect(f"file:{data / 'study.db'}?mode=ro", uri=True, timeout=5)
                    running = db.execute(query, (min_position,)).fetchone()[0]
                    db.close()
                except sqlite3.OperationalError:
                    running = 0
                if running:
                    proc.send_signal(signal.SIGKILL)
                    proc.wait(10)
                    return
            time.sleep(0.005)
        raise AssertionError("no episode to kill")
    finally:
        if proc.poll() is None:
            proc.kill()


def test_sigkill_mid_episode_then_rerun_gives_the_uninterrupted_data(tmp_path: Path) -> None:
    protocol = small_protocol(tmp_path, task="reacher", participants=1, episodes=3)
    clean, killed = tmp_path / "clean", tmp_path / "killed"
    args = ["run", "--participant", "1", "--simulated", "--protocol", str(protocol)]
    study(*args, "--data-dir", str(clean))
    _kill_mid_episode([*args, "--data-dir", str(killed)], killed, min_position=1)
    db = sqlite3.connect(killed / "study.db")
    assert db.execute("SELECT COUNT(*) FROM episodes WHERE status = 'running'").fetchone()[0] == 1
    completed_before = db.execute("SELECT COUNT(*) FROM episodes WHERE status = 'completed'").fetchone()[0]
    db.close()
    study(*args, "--data-dir", str(killed))
    assert_same_data(clean, killed)
    db = sqlite3.connect(killed / "study.db")
    statuses = dict(db.execute("SELECT status, COUNT(*) FROM episodes GROUP BY status").fetchall())
    assert statuses.get("running", 0) == 0 and statuses["interrupted"] == 1
    assert statuses["completed"] > completed_before
    sessions = db.execute("SELECT status FROM sessions ORDER BY id").fetchall()
    assert [s[0] for s in sessions] == ["interrupted", "completed"]  # the killed one is closed on resume


def test_simulate_gives_the_same_data_with_one_or_two_workers(tmp_path: Path) -> None:
    protocol = small_protocol(tmp_path, participants=2, episodes=2)
    one, two = tmp_path / "one", tmp_path / "two"
    study("simulate", "--protocol", str(protocol), "--data-dir", str(one), "--workers", "1")
    study("simulate", "--protocol", str(protocol), "--data-dir", str(two), "--workers", "2")
    assert_same_data(one, two)
    assert sorted(load_tables(one)["attempts"]["participant"]) == [1, 2]
    status = study("status", "--protocol", str(protocol), "--data-dir", str(two)).stdout
    assert status.count("2/2 done") == 2 * 4  # every participant, every condition
    exported = study("export", "--protocol", str(protocol), "--data-dir", str(two), "--format", "csv").stdout
    steps = pd.read_csv(two / "export" / "steps.csv")
    assert len(steps) == load_tables(two)["episodes"]["length"].sum() and "steps.csv" in exported
    again = study("export", "--protocol", str(protocol), "--data-dir", str(two), check=False)
    assert again.returncode == 2 and "--overwrite" in again.stderr
    study("export", "--protocol", str(protocol), "--data-dir", str(two), "--format", "parquet")
    assert len(pd.read_parquet(two / "export" / "questionnaires.parquet")) == 2 * 4


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A tiny protocol and a data directory in which participant 1 has completed."""
    root = tmp_path_factory.mktemp("tiny")
    protocol = small_protocol(root, participants=2, episodes=2)
    study("run", "--participant", "1", "--simulated", "--protocol", str(protocol), "--data-dir", str(root / "data"))
    return protocol, root / "data"


def copy_study(tiny_study: tuple[Path, Path], tmp_path: Path) -> tuple[Path, Path]:
    protocol, data = tiny_study
    shutil.copy(protocol, tmp_path / protocol.name)
    shutil.copytree(data, tmp_path / "data")
    return tmp_path / protocol.name, tmp_path / "data"


def _fingerprint(data: Path) -> str:
    return "".join(hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(data.glob("study.db*")))


@pytest.mark.parametrize(
    ("find", "replace", "expected"),
    [("  max_per_condition: 2", "  max_per_conditon: 2", "episodes.max_per_conditon"),
     ("seed: 7", "seed: seven", "seed"),
     ("  max_per_condition: 2", "  max_per_condition: -3", "episodes.max_per_condition")],
)
def test_bad_protocol_exits_2_with_location_and_leaves_the_store_alone(
        tiny_study: tuple[Path, Path], tmp_path: Path, find: str, replace: str, expected: str) -> None:
    protocol, data = copy_study(tiny_study, tmp_path)
    before = _fingerprint(data)
    text = protocol.read_text()
    assert find in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(find, replace))
    line = next(i for i, row in enumerate(bad.read_text().splitlines(), start=1) if replace.strip() in row)
    result = study("run", "--participant", "2", "--simulated", "--protocol", str(bad), "--data-dir", str(data),
                   check=False)
    assert result.returncode == 2
    assert f"bad.yaml:{line}:" in result.stderr and expected in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) <= 3
    assert _fingerprint(data) == before
    assert study("validate", str(bad), check=False).returncode == 2


def test_a_changed_protocol_is_refused_until_allowed(tiny_study: tuple[Path, Path], tmp_path: Path) -> None:
    protocol, data = copy_study(tiny_study, tmp_path)
    protocol.write_text(protocol.read_text().replace("evaluation_rollouts: 2", "evaluation_rollouts: 3"))
    refused = study("run", "--participant", "2", "--simulated", "--protocol", str(protocol), "--data-dir",
                    str(data), check=False)
    assert refused.returncode == 2 and "episodes.evaluation_rollouts" in refused.stderr
    study("run", "--participant", "2", "--simulated", "--protocol", str(protocol), "--data-dir", str(data),
          "--allow-protocol-change")
    versions = load_tables(data, include_steps=False)["protocol_versions"]
    assert len(versions) == 2 and "evaluation_rollouts: 3" in versions["text"].iloc[1]


def test_an_unknown_participant_is_refused(tmp_path: Path) -> None:
    unknown = study("run", "--participant", "99", "--simulated", "--protocol", str(DEMO), "--data-dir",
                    str(tmp_path), check=False)
    assert unknown.returncode == 2 and "99" in unknown.stderr and "Traceback" not in unknown.stderr
