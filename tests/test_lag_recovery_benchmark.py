"""The lag-recovery benchmark end to end at a tiny size, and its refusal of a profile without the task."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml

from benchmarks import lag_recovery

ROOT = Path(__file__).resolve().parent.parent
PROFILE = ROOT / "protocols" / "calibrated-2020.yaml"


def test_the_lag_follows_a_set_delay_in_cartpole_action_space(tmp_path: Path, capsys) -> None:
    # a careful teacher of its own (how far the shipped profile's keys read a delay is what the benchmark
    # measures, not what this test asserts)
    data = yaml.safe_load(PROFILE.read_text())
    careful = {"error_probability": 0.0, "dead_band_scale": 1.0, "feedback_probability": 1.0,
               "decision_interval": 1, "press_steps": 1}
    for space in ("state", "action"):
        data["tasks"]["cartpole"][space]["teacher"].update(careful)
        data["tasks"]["cartpole"][space]["variation"] = {}
    profile = tmp_path / "careful.yaml"
    profile.write_text(yaml.safe_dump(data))
    out = tmp_path / "lag.json"
    code = lag_recovery.main(["--profile", str(profile), "--tasks", "cartpole", "--values", "0,8", "--people", "3",
                              "--episodes", "3", "--out", str(out)])
    assert code == 0
    record = json.loads(out.read_text())
    lags: dict[tuple[str, int], list[int]] = {}
    for r in record["rows"]:
        lags.setdefault((r["space"], r["value"]), []).append(r["lag"])
    # every person's keys are compared (in state space a person whose few keys all fell where the rule
    # wants nothing has no row: CartPole compares the keyed steps only)
    assert {len(lags[("action", d)]) for d in (0, 8)} == {3}
    # keys are actions: a later reaction lags more
    assert np.median(lags[("action", 8)]) >= np.median(lags[("action", 0)]) + 4, lags
    assert record["slopes"]["cartpole/action"] > 0.5
    assert "slope of measured lag" in capsys.readouterr().out


def test_a_profile_without_the_task_is_refused_with_its_name(tmp_path: Path, capsys) -> None:
    data = yaml.safe_load(PROFILE.read_text())
    del data["tasks"]["reacher"]
    path = tmp_path / "no-reacher.yaml"
    path.write_text(yaml.safe_dump(data))
    code = lag_recovery.main(["--profile", str(path), "--tasks", "reacher", "--out", str(tmp_path / "x.json")])
    assert code == 2
    err = capsys.readouterr().err
    assert str(path) in err and "reacher" in err
    assert not (tmp_path / "x.json").exists()


def test_a_value_the_teacher_does_not_allow_is_refused_before_anything_runs(tmp_path: Path, capsys) -> None:
    out = tmp_path / "x.json"
    assert lag_recovery.main(["--field", "error_probability", "--values", "0,0.9", "--out", str(out)]) == 2
    assert "error_probability" in capsys.readouterr().err and not out.exists()
    assert lag_recovery.main(["--values", "2.5", "--out", str(out)]) == 2  # a delay counts whole steps
    assert "reaction_delay" in capsys.readouterr().err and not out.exists()
