"""The learning benchmark end to end at its quick size: the protocol's teachers, its JSON, its refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.learning import main


def test_the_quick_learning_benchmark_runs_the_protocols_teachers_and_writes_its_record(tmp_path: Path) -> None:
    out = tmp_path / "learning.json"
    main(["--quick", "--out", str(out)])
    record = json.loads(out.read_text())
    assert record["args"]["protocol"].endswith("tips-corl2020.yaml") and record["args"]["oracle"] is False
    assert record["machine"]["processor"] and record["machine"]["software"]["torch"] != "not installed"
    runs = {(r["task"], r["method"], r["seed"]) for r in record["runs"]}
    assert runs == {("cartpole", m, s) for m in ("tips", "dcoach") for s in (0, 1)}
    assert all(1 <= len(r["episodes"]) <= 10 for r in record["runs"])
    assert [row[:2] for row in record["summary"]["rows"]] == [["cartpole", "tips"], ["cartpole", "dcoach"]]


def test_the_learning_benchmark_refuses_a_task_its_protocol_lacks(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--tasks", "fishing", "--out", str(tmp_path / "x.json")])
    assert exit_.value.code == 2 and "'fishing' is not a task of" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
