"""What the CLI tests share: the real `study` command in a subprocess, small protocols, data comparison."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import yaml

from study.tables import load_tables

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "protocols" / "demo.yaml"


def study(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", COLUMNS="200")
    result = subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=600)
    if check and result.returncode != 0:
        raise AssertionError(f"study {' '.join(args)} exited {result.returncode}:\n{result.stderr}")
    return result


def demo_data() -> dict:
    """demo.yaml as data, its simulated participants' profile file named by absolute path (so that a
    copy written elsewhere still finds it)."""
    data = yaml.safe_load(DEMO.read_text())
    profile = data.get("simulated", {}).get("profile", "oracle")
    if profile != "oracle":
        data["simulated"]["profile"] = str(DEMO.parent / profile)
    return data


def small_protocol(tmp_path: Path, task: str = "cartpole", participants: int = 2, episodes: int = 2,
                   name: str = "tiny", **overrides: object) -> Path:
    """demo.yaml with one task group and fewer episodes."""
    data = demo_data()
    data["name"] = name
    group = {"task": task, "participants": participants}
    group_overrides = {"cartpole": {}, "reacher": {"n_explore": 300, "fdm_epochs": 5},
                       "lunarlander": {"n_explore": 500, "fdm_epochs": 2}}[task]
    if group_overrides:
        group["overrides"] = group_overrides
    data["tasks"] = [group]
    data["episodes"] = {"max_per_condition": episodes, "evaluation_rollouts": 2, "practice": 1}
    data.update(overrides)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def comparable(data_dir: Path) -> dict[str, pd.DataFrame]:
    """The stored data without wall-clock times, host names and row ids."""
    t = load_tables(data_dir)
    return {
        "episodes": t["episodes"][["participant", "attempt", "condition", "episode", "practice", "seed", "return",
                                   "length", "feedback_steps", "terminated", "participant_stopped"]],
        "steps": t["steps"].drop(columns=["wall_time", "episode_status"]),
        "evaluations": t["evaluations"],
        "questionnaires": t["questionnaires"].drop(columns=["submitted"]),
        "conditions": t["conditions"][["participant", "attempt", "condition", "position", "method", "status",
                                       "stop_reason"]],
    }


def assert_same_data(a: Path, b: Path) -> None:
    left, right = comparable(a), comparable(b)
    for name in left:
        pd.testing.assert_frame_equal(left[name].reset_index(drop=True), right[name].reset_index(drop=True),
                                      obj=name)


def children(pid: int) -> set[int]:
    """The pool's worker processes: children of ``pid`` that are spawned Python workers or forks of it
    (same command line; the spawn start uses a helper too)."""
    try:
        parent_cmdline = (Path("/proc") / str(pid) / "cmdline").read_bytes()
    except OSError:
        return set()
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if int(fields[1]) == pid and (b"spawn_main" in cmdline or cmdline == parent_cmdline):
                found.add(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def survivors(pids: set[int], seconds: float = 5.0) -> list[int]:
    """Those of ``pids`` still alive after waiting up to ``seconds`` for them to exit; each is then killed."""
    deadline = time.time() + seconds
    while any(alive(p) for p in pids) and time.time() < deadline:
        time.sleep(0.05)
    left = [p for p in pids if alive(p)]
    for p in left:
        os.kill(p, signal.SIGKILL)
    return left
