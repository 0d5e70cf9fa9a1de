"""Executors: the same data on a process pool, with the driver as the only writer, and on a real Ray cluster.

The Ray tests start a real head on loopback (``ray start --head`` in a temporary directory, with
RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 for head and driver so it binds to 127.0.0.1 only), run the real
CLI against it, and stop it with SIGTERM. They are skipped, with the reason, where Ray is not installed.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from helpers import ROOT, assert_same_data, small_protocol, study

from benchmarks.common import LOOPBACK, LocalRayHead, data_digests, free_port
from study.executors import ProcessExecutor, ray_available, start_method
from study.simulation import simulate
from study.store import Store, export_set, import_set

RAY_MISSING = ray_available()
needs_ray = pytest.mark.skipif(RAY_MISSING is not None, reason=RAY_MISSING or "")
TASKS = [{"task": "cartpole", "participants": "1-2", "overrides": {"n_explore": 200, "fdm_epochs": 3}},
         {"task": "reacher", "participants": "2", "overrides": {"n_explore": 200, "fdm_epochs": 3, "max_steps": 60}}]
# participant 2 does both tasks: two sets


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A protocol of 2 participants and 3 sets (participant 2 does CartPole and Reacher; conditions TIPS
    and D-COACH) and its run on the process pool (workers writing the store)."""
    root = tmp_path_factory.mktemp("executors")
    protocol = small_protocol(root, episodes=1, name="exec", tasks=TASKS)
    data = yaml.safe_load(protocol.read_text())
    data["episodes"]["practice"] = 0
    data["conditions"] = [c for c in data["conditions"] if c["id"] in ("tips", "dcoach")]
    protocol.write_text(yaml.safe_dump(data, sort_keys=False))
    study("simulate", "--protocol", str(protocol), "--data-dir", str(root / "pool"), "--workers", "2")
    return protocol, root / "pool"


def test_a_participant_killed_half_way_is_finished_by_a_detached_job(tiny: tuple[Path, Path], tmp_path: Path) -> None:
    """Partial data of a set (an interrupted episode, a running session, checkpoints) go to the job and
    come back merged: the result equals the uninterrupted run, the interrupted episode kept."""
    protocol, reference = tiny
    data = tmp_path / "killed"
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", STUDY_DIE_AT="step:90")
    killed = subprocess.run([sys.executable, "-m", "study_cli", "run", "--participant", "2", "--task", "reacher",
                             "--simulated",
                             "--protocol", str(protocol), "--data-dir", str(data)], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=600)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    simulate(protocol, data, [1, 2], executor=ProcessExecutor(2, remote=True))  # the driver writes, as on Ray
    assert_same_data(reference, data)
    db = sqlite3.connect(f"file:{data / 'study.db'}?mode=ro", uri=True)
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    def sessions(task: str) -> list[str]:
        return [r[0] for r in db.execute("SELECT status FROM sessions WHERE participant = 2 AND task = ? ORDER BY id",
                                         (task,))]

    assert sessions("reacher") == ["interrupted", "completed"] and sessions("cartpole") == ["completed"]
    assert db.execute("SELECT COUNT(*) FROM episodes WHERE status = 'interrupted'").fetchone()[0] == 1
    assert db.execute("SELECT COUNT(*) FROM episodes WHERE status = 'running'").fetchone()[0] == 0


def test_spawned_workers_store_what_the_clis_forked_workers_stored(tiny: tuple[Path, Path], tmp_path: Path) -> None:
    """`study simulate` forks its workers on Linux (they start with the driver's imports); fresh spawned
    interpreters must store the same data, or a worker depended on what the driver had done."""
    protocol, reference = tiny
    simulate(protocol, tmp_path / "spawned", [1, 2], executor=ProcessExecutor(2, method="spawn"))
    assert_same_data(reference, tmp_path / "spawned")


def test_workers_are_forked_only_while_no_other_thread_runs() -> None:
    code = "from study.executors import start_method; print(start_method())"
    fresh = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert fresh.stdout.strip() == ("fork" if sys.platform.startswith("linux") else "spawn"), fresh.stderr
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert start_method() == "spawn"
    finally:
        stop.set()
        other.join()


def test_export_then_import_into_a_fresh_store_copies_every_row_and_checkpoint_of_the_set(
        tiny: tuple[Path, Path], tmp_path: Path) -> None:
    _, reference = tiny
    source = Store(reference)
    try:
        data = export_set(source, 2, "reacher")
        other = export_set(source, 2, "cartpole")
    finally:
        source.close()
    copy = Store(tmp_path / "copy")
    try:
        import_set(copy, data, keep_ids=True)
        again = export_set(copy, 2, "reacher")
        assert export_set(copy, 2, "cartpole").count("episodes") == 0  # the other set stayed behind
    finally:
        copy.close()
    assert again.rows == data.rows and again.files == data.files and data.files
    assert all(path.startswith("checkpoints/p002/reacher/") for path in data.files)
    assert not set(data.files) & set(other.files)
    assert data.count("steps") > 0 and data.count("questionnaires") == 2
    assert {r[data.columns["episodes"].index("task")] for r in data.rows["episodes"]} == {"reacher"}


# ------------------------------------------------------------------------------------------------ Ray


@pytest.fixture(scope="module")
def ray_head() -> Iterator[LocalRayHead]:
    """A Ray head on 127.0.0.1 with 2 CPUs in a temporary directory."""
    with LocalRayHead(2) as head:
        yield head


def ray_study(*args: str, cluster: dict[str, str] = LOOPBACK) -> subprocess.CompletedProcess:
    """``study ARGS`` as a Ray driver; ``cluster``: the head's environment (loopback, its token)."""
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", COLUMNS="200", **cluster)
    return subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=600)


@needs_ray
def test_simulate_on_a_ray_cluster_stores_the_process_pools_data(tiny: tuple[Path, Path], ray_head: LocalRayHead,
                                                                  tmp_path: Path) -> None:
    protocol, reference = tiny
    result = ray_study("simulate", "--protocol", str(protocol), "--data-dir", str(tmp_path / "ray"),
                       "--executor", "ray", "--address", ray_head.address, cluster=ray_head.env)
    assert result.returncode == 0, result.stderr
    assert "on ray (2 at once)" in result.stdout
    assert_same_data(reference, tmp_path / "ray")
    assert data_digests(reference) == data_digests(tmp_path / "ray")
    db = sqlite3.connect(f"file:{tmp_path / 'ray' / 'study.db'}?mode=ro", uri=True)
    assert {r[0] for r in db.execute("SELECT status FROM sessions")} == {"completed"}


@needs_ray
def test_a_killed_ray_driver_resumes_without_redoing_finished_sets(tiny: tuple[Path, Path], ray_head: LocalRayHead,
                                                                           tmp_path: Path) -> None:
    protocol, reference = tiny
    data = tmp_path / "ray-killed"
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", **ray_head.env)
    args = [sys.executable, "-m", "study_cli", "simulate", "--protocol", str(protocol), "--data-dir", str(data),
            "--executor", "ray", "--address", ray_head.address]
    driver = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    first = []
    while time.time() < deadline and not first and driver.poll() is None:  # until one participant is written
        time.sleep(0.2)
        if (data / "study.db").exists():
            with sqlite3.connect(f"file:{data / 'study.db'}?mode=ro", uri=True, timeout=30) as db:
                if db.execute("SELECT 1 FROM sqlite_master WHERE name = 'attempts'").fetchone():  # made by now
                    first = db.execute("SELECT participant, task, ended FROM attempts "
                                       "WHERE status = 'completed'").fetchall()
    driver.send_signal(signal.SIGKILL)
    driver.wait(30)
    assert first, "no set finished before the kill"
    result = ray_study(*args[3:], cluster=ray_head.env)
    assert result.returncode == 0, result.stderr
    assert_same_data(reference, data)
    with sqlite3.connect(f"file:{data / 'study.db'}?mode=ro", uri=True) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        for participant, task, ended in first:  # finished before the kill: not run again
            of_set = "WHERE participant = ? AND task = ?", (participant, task)
            assert db.execute(f"SELECT COUNT(*) FROM sessions {of_set[0]}", of_set[1]).fetchone()[0] == 1
            assert db.execute(f"SELECT ended FROM attempts {of_set[0]}", of_set[1]).fetchone()[0] == ended


@needs_ray
def test_a_driver_without_the_clusters_token_is_refused_and_stores_nothing(ray_head: LocalRayHead,
                                                                           tmp_path: Path) -> None:
    protocol = small_protocol(tmp_path, participants=1, episodes=1)
    wrong = dict(ray_head.env, RAY_AUTH_TOKEN="0" * 64)
    result = ray_study("simulate", "--protocol", str(protocol), "--data-dir", str(tmp_path / "d"), "--executor", "ray",
                       "--address", ray_head.address, cluster=wrong)
    assert result.returncode == 2 and "cannot connect to the Ray cluster" in result.stderr, result.stderr[-2000:]
    assert not (tmp_path / "d" / "study.db").exists()


@needs_ray
def test_a_ray_address_nobody_listens_on_is_one_error_line(tmp_path: Path) -> None:
    protocol = small_protocol(tmp_path, participants=1, episodes=1)
    result = ray_study("simulate", "--protocol", str(protocol), "--data-dir", str(tmp_path / "d"), "--executor", "ray",
                       "--address", f"127.0.0.1:{free_port()}")
    assert result.returncode == 2 and "cannot connect to the Ray cluster" in result.stderr, result.stderr


def test_ray_options_need_the_ray_executor(tmp_path: Path) -> None:
    protocol = small_protocol(tmp_path, participants=1, episodes=1)
    result = study("simulate", "--protocol", str(protocol), "--data-dir", str(tmp_path / "d"), "--address",
                   "127.0.0.1:1", check=False)
    assert result.returncode == 2 and "--address is for --executor ray" in result.stderr
    assert not (tmp_path / "d" / "study.db").exists()
