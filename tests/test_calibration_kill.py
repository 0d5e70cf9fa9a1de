"""A fit killed in the middle, and two fits into one storage: no worker left behind, no trial lost or mixed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from helpers import ROOT, children, study, survivors

from analysis.calibration import fit
from analysis.calibration.run import sole_writer
from study.importers.tips2020 import import_tips2020

MINI = ROOT / "tests" / "fixtures" / "legacy_mini"


@pytest.fixture(scope="module")
def mini_people(tmp_path_factory: pytest.TempPathFactory) -> Path:
    people = tmp_path_factory.mktemp("mini") / "people"
    import_tips2020(MINI, people)
    return people


def trials(storage: Path) -> dict[str, list[optuna.trial.FrozenTrial]]:
    url = f"sqlite:///{storage}"
    return {name: optuna.load_study(study_name=name, storage=url).trials
            for name in optuna.get_all_study_names(storage=url)}


def running(storage: Path) -> int:
    try:
        return sum(t.state == optuna.trial.TrialState.RUNNING for ts in trials(storage).values() for t in ts)
    except Exception:  # the storage is still being made by the fit: nothing runs yet
        return 0


def test_a_fit_killed_mid_trial_leaves_no_worker_behind_and_its_running_trials_for_the_next_fit(
        tmp_path: Path, mini_people: Path) -> None:
    out = tmp_path / "fitted.yaml"
    storage = out.with_suffix(".optuna.db")
    args = ["calibrate", "--data", str(mini_people), "--out", str(out), "--tasks", "cartpole"]
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "study_cli", *args, "--budget", "40", "--workers", "2"], cwd=ROOT,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: set[int] = set()
    deadline = time.time() + 180
    # (one study may be done within a second: CartPole's action-space perception is that cheap)
    while time.time() < deadline and not (len(workers) >= 2 and running(storage) >= 1):
        workers |= children(proc.pid)
        time.sleep(0.05)
    assert len(workers) >= 2 and running(storage) >= 1, "the fit's workers never ran a trial"
    workers |= children(proc.pid)  # every worker alive at the kill
    proc.send_signal(signal.SIGTERM)
    proc.wait(10)
    assert survivors(workers) == []  # no orphan goes on writing trials into the storage
    stale = [t for ts in trials(storage).values() for t in ts if t.state == optuna.trial.TrialState.RUNNING]
    assert stale  # what the next fit finds (one of those seen running may have finished before the kill)


def test_a_trial_a_killed_fit_left_running_is_failed_and_a_start_it_was_running_is_tried_again(tmp_path: Path) -> None:
    people = {"teleop_return/teleop_action": (0.5, 0.1)}
    url = f"sqlite:///{tmp_path / 's.db'}"

    def job(budget: int) -> fit.Job:
        return fit.Job(url, "cartpole/perception/action", "perception", "cartpole", {}, "action", people,
                       fit.Settings(budget=budget, seed=1, people=2, teleop_episodes=1, select=0), cap=50,
                       also=({"error_probability": 0.2},))

    assert fit.run_study(job(1)).trials == 1  # the first start; the second waits
    held = optuna.load_study(study_name=job(1).name, storage=url)
    killed_start = held.ask()  # a fit killed while it ran the second start
    start = held.trials[killed_start.number].system_attrs["fixed_params"]
    assert start["error_probability"] == 0.2
    result = fit.run_study(job(2))
    after = optuna.load_study(study_name=job(1).name, storage=url).trials
    assert after[killed_start.number].state == optuna.trial.TrialState.FAIL
    (again,) = after[killed_start.number + 1:]
    assert again.state == optuna.trial.TrialState.COMPLETE and again.params["error_probability"] == 0.2
    assert result.trials == 2 and result.resumed == 1

    killed_free = optuna.load_study(study_name=job(1).name, storage=url).ask()  # a trial the sampler chose
    fit.run_study(job(2))  # the budget is reached: nothing runs, the stale trial is failed and not repeated
    after = optuna.load_study(study_name=job(1).name, storage=url).trials
    assert after[killed_free.number].state == optuna.trial.TrialState.FAIL and len(after) == killed_free.number + 1


def test_a_second_fit_into_a_storage_in_use_is_refused_and_touches_nothing(tmp_path: Path, mini_people: Path) -> None:
    out = tmp_path / "fitted.yaml"
    storage = out.with_suffix(".optuna.db")
    with sole_writer(storage):
        result = study("calibrate", "--data", str(mini_people), "--out", str(out), "--budget", "1",
                       "--tasks", "cartpole", check=False)
    assert result.returncode == 2
    message = " ".join((result.stdout + result.stderr).split())
    assert str(storage) in message.replace(" ", "") or storage.name in message
    assert "another `study calibrate`" in message
    assert storage.stat().st_size == 0 and not out.exists()
