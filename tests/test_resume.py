"""A run killed between any two of its writes resumes to exactly the data of an uninterrupted run.

`study.faults` SIGKILLs the real CLI process the n-th time it reaches a phase (``STUDY_DIE_AT``);
the same command then resumes, and every stored table must equal the uninterrupted run's.
"""

from __future__ import annotations

import os
import pickle
import signal
import sqlite3
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import ROOT, assert_same_data, children, small_protocol, study, survivors

from study import design
from study.faults import PHASES
from study.protocol import load_protocol
from study.session import condition_info
from study.simulation import simulated_participant
from study.state_format import HEADER, load_state
from study.store import SCHEMA_VERSION, StoreError
from tips.dynamics import explore_once


def first_learning_episode(protocol: Path, participant: int) -> int:
    """1-based count of episodes up to the first episode of the participant's first learning condition."""
    p = load_protocol(protocol)
    order = design.assign(p, participant).conditions
    first = next(i for i, c in enumerate(order) if p.condition(c).method in ("tips", "dcoach"))
    return p.episodes.practice + first * p.episodes.max_per_condition + 1


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A tiny CartPole protocol (2 episodes per condition) and its uninterrupted run of participant 1."""
    root = tmp_path_factory.mktemp("clean")
    protocol = small_protocol(root, participants=1, episodes=2, name="kill")
    study("run", "--participant", "1", "--simulated", "--protocol", str(protocol), "--data-dir", str(root / "data"))
    return protocol, root / "data"


def die_at(phase: str, protocol: Path) -> int:
    """Which occurrence of ``phase`` to die at: inside the first learning condition where it matters."""
    episode = first_learning_episode(protocol, 1)
    return {"condition_started": 3, "step": 150, "steps_flushed": 5, "evaluated": 1, "checkpointed": episode,
            "committed": episode, "decided": episode, "decision_stored": episode, "questionnaire": 2,
            "condition_ended": 3}[phase]


def mid_first_learning_episode(protocol: Path, reference: Path) -> int:
    """The number of steps the reference run took up to halfway through its first learning episode."""
    p = load_protocol(protocol)
    learning = [c.id for c in p.conditions if c.method in ("tips", "dcoach")]
    db = sqlite3.connect(f"file:{reference / 'study.db'}?mode=ro", uri=True)
    episodes = db.execute("SELECT condition, length FROM episodes WHERE status = 'completed' ORDER BY id").fetchall()
    db.close()
    first = next(i for i, (condition, _) in enumerate(episodes) if condition in learning)
    return sum(length for _, length in episodes[:first]) + max(1, episodes[first][1] // 2)


def run_killed(protocol: Path, data: Path, die_at_spec: str, **env: str) -> list[str]:
    """Participant 1 through the real CLI into ``data``, SIGKILLed at ``die_at_spec`` (PHASE:N);
    returns the command's arguments, to resume it with."""
    args = ["run", "--participant", "1", "--simulated", "--protocol", str(protocol), "--data-dir", str(data)]
    killed = subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, capture_output=True, text=True,
                            timeout=600, env=dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1",
                                                  STUDY_DIE_AT=die_at_spec, **env))
    assert killed.returncode == -signal.SIGKILL, f"never reached {die_at_spec}:\n{killed.stderr}"
    return args


@pytest.mark.parametrize("phase", PHASES)
def test_a_run_killed_at_any_phase_resumes_to_the_uninterrupted_data(
        clean: tuple[Path, Path], tmp_path: Path, phase: str) -> None:
    protocol, reference = clean
    data = tmp_path / "killed"
    if phase == "steps_flushed":  # every step flushed: die halfway through the first learning episode
        at, flush = mid_first_learning_episode(protocol, reference), "0"
    else:  # steps are flushed within CartPole's short episodes too
        at, flush = die_at(phase, protocol), "0.02"
    args = run_killed(protocol, data, f"{phase}:{at}", STUDY_FLUSH_SECONDS=flush)
    study(*args)
    assert_same_data(reference, data)
    db = sqlite3.connect(f"file:{data / 'study.db'}?mode=ro", uri=True)
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    sessions = [r[0] for r in db.execute("SELECT status FROM sessions ORDER BY id")]
    assert sessions == ["interrupted", "completed"]
    assert db.execute("SELECT COUNT(*) FROM episodes WHERE status = 'running'").fetchone()[0] == 0


def test_a_run_resumes_from_checkpoints_written_by_torch_save(clean: tuple[Path, Path], tmp_path: Path) -> None:
    """Checkpoints written before they had a format of their own (by torch.save, in its zip layout
    and in its older one) still resume."""
    protocol, reference = clean
    data = tmp_path / "torch-saved"
    args = run_killed(protocol, data, f"committed:{die_at('committed', protocol) + 1}")
    written = sorted((data / "checkpoints").rglob("*.pt"))
    assert len(written) >= 2
    for i, path in enumerate(written):
        assert path.read_bytes().startswith(HEADER)
        state = load_state(path)
        torch.save(state, path, _use_new_zipfile_serialization=i % 2 == 0)
        assert zipfile.is_zipfile(path) == (i % 2 == 0)
    study(*args)
    assert_same_data(reference, data)


def test_a_version_2_store_killed_between_saving_and_storing_a_decision_resumes_with_the_files_decision(
        clean: tuple[Path, Path], tmp_path: Path) -> None:
    """Version 2 saved the decision with the participant's state in a file, then stored it: a run
    killed in between, resumed by this code (which upgrades the store), takes the file's decision
    instead of asking again (the file here says stop, where asking again would go on)."""
    protocol, _ = clean
    data = tmp_path / "v2"
    args = run_killed(protocol, data, f"decision_stored:{die_at('decision_stored', protocol)}")
    # the same moment as version 2 left it: the state in the decision file, the decision not stored
    db = sqlite3.connect(data / "study.db", isolation_level=None)
    key = db.execute("SELECT d.participant, d.task, d.attempt, d.condition, d.episode, d.state FROM decisions d "
                     "JOIN episodes e USING (participant, task, attempt, condition, episode) "
                     "ORDER BY e.id DESC LIMIT 1").fetchone()
    decision = pickle.loads(key[5])
    assert decision["go_on"]
    folder = data / db.execute("SELECT checkpoints FROM attempts").fetchone()[0]
    torch.save(decision | {"go_on": False}, folder / f"{key[3]}.ep{key[4]:03d}.decision.pt")
    where = "participant = ? AND task = ? AND attempt = ? AND condition = ?"
    db.execute(f"UPDATE episodes SET participant_stopped = NULL WHERE {where} AND episode = ?", key[:5])
    db.execute("DROP TABLE decisions")
    db.execute("UPDATE meta SET value = '2' WHERE key = 'schema_version'")
    db.close()
    study(*args)
    db = sqlite3.connect(f"file:{data / 'study.db'}?mode=ro", uri=True)
    assert db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0] == str(SCHEMA_VERSION)
    episodes = db.execute(f"SELECT episode, participant_stopped FROM episodes WHERE {where} AND status = 'completed' "
                          "ORDER BY episode", key[:4]).fetchall()
    assert episodes[-1] == (key[4], 1)
    assert db.execute(f"SELECT stop_reason FROM conditions WHERE {where}", key[:4]).fetchone()[0] == "participant"


def test_a_bad_die_at_setting_is_an_error() -> None:
    env = dict(os.environ, STUDY_DIE_AT="nowhere:1")
    result = subprocess.run([sys.executable, "-c", "import study.faults"], cwd=ROOT, env=env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode != 0 and "expected PHASE:N" in result.stderr


@pytest.mark.parametrize("when", ["starting", "running"])
def test_killing_simulate_leaves_no_worker_running(tmp_path: Path, when: str) -> None:
    """Killed while its workers import (before any job) or while they run jobs, simulate leaves none behind."""
    protocol = small_protocol(tmp_path, participants=2, episodes=2)
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "study_cli", "simulate", "--protocol", str(protocol),
                             "--data-dir", str(tmp_path / "data"), "--workers", "2"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wanted = 1 if when == "starting" else 2
    workers: set[int] = set()
    deadline = time.time() + 120
    while len(workers) < wanted and time.time() < deadline:
        workers |= children(proc.pid)
        time.sleep(0.01)
    assert len(workers) >= wanted, "the pool's workers never started"
    if when == "running":
        time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    assert survivors(workers) == []
    if when == "running":
        study("simulate", "--protocol", str(protocol), "--data-dir", str(tmp_path / "data"), "--workers", "2")


def test_the_worker_guard_starts_before_any_heavy_import() -> None:
    """A spawned worker imports the guard to run it first: the guard itself must not pull in torch or
    the environments, or a parent killed during those seconds of imports leaves the worker running."""
    code = "import sys, study.worker_guard; print(sorted(m for m in ('torch', 'gymnasium', 'mujoco', 'numpy') " \
           "if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.strip() == "[]", result.stdout + result.stderr


def test_the_conditions_that_explore_start_from_the_sets_one_exploration(clean: tuple[Path, Path]) -> None:
    protocol, data = clean
    p = load_protocol(protocol)
    a = design.assign(p, 1)
    task = p.make_task(1, a.task)
    explored = explore_once(task, design.exploration_seed(a.seed), task.make_env())["experience"]["data"]["obs"]
    kept = {}
    for cid in ("teleop_state", "tips"):
        (last,) = sorted((data / "checkpoints").rglob(f"{cid}.ep*[0-9].pt"))
        kept[cid] = load_state(last)["agent"]["dynamics"]["experience"]["data"]["obs"]
        np.testing.assert_array_equal(kept[cid][:task.n_explore], explored)  # E starts with the shared exploration
        assert len(kept[cid]) > task.n_explore  # and goes on with the condition's own steps
    assert not np.array_equal(kept["teleop_state"][task.n_explore:], kept["tips"][task.n_explore:])


def test_a_checkpoint_whose_teacher_lacks_a_newer_parameter_is_refused_with_what_to_do(tmp_path: Path) -> None:
    p = load_protocol(small_protocol(tmp_path, participants=1, episodes=2, name="older"))
    task = p.make_task(1)
    participant = simulated_participant(p, 1)
    tips = next(c for c in p.conditions if c.method == "tips")
    participant.begin_condition(condition_info(p, 1, task, tips, 0, 2))
    saved = pickle.loads(pickle.dumps(participant.state_dict()))
    participant.load_state_dict(saved)  # a checkpoint of this version resumes
    older = pickle.loads(pickle.dumps(participant.state_dict()))
    del vars(older["teacher"].params)["press_steps"]  # as a version before that field pickled it
    with pytest.raises(StoreError, match=r"older version .* no press_steps.*--redo"):
        participant.load_state_dict(older)
