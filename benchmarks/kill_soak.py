"""Kill real runs at random times, resume them, and compare every stored table with an uninterrupted run.

Each trial starts `study run --participant 1 --simulated` or `study simulate --workers 2` on a tiny
CartPole protocol in a fresh data directory, SIGKILLs it at a random moment (seeded) one to three
times, then runs the same command to the end. The kill times are drawn up to the length of an
uninterrupted run, re-estimated whenever a whole run finishes before its kill (a machine whose load
falls would otherwise see most kills miss); trials go on past ``--trials`` until 50 kills landed.
A trial passes when every table (clock columns aside) equals the uninterrupted run's, SQLite's
integrity check is clean, no session or episode is left `running`, and no worker of a killed
`simulate` outlives it by more than 5 s.

    python -m benchmarks.kill_soak [--trials 50] [--seed 0]

Exits 1 when a bar fails (any differing table, integrity failure, orphan, or fewer than 50 kills).
"""

from __future__ import annotations

import argparse
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from benchmarks import common

ROOT = Path(__file__).resolve().parents[1]
MIN_KILLS = 50
ENV = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", SDL_VIDEODRIVER="dummy")


def tiny_protocol(directory: Path) -> Path:
    demo = common.with_profile(ROOT / "protocols" / "demo.yaml", None, directory)  # its profile file beside it
    data = yaml.safe_load(demo.read_text())
    data["name"] = "kill-soak"
    data["tasks"] = [{"task": "cartpole", "participants": 2}]
    data["episodes"] = {"max_per_condition": 3, "evaluation_rollouts": 2, "practice": 1}
    path = directory / "kill-soak.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def command(kind: str, protocol: Path, data: Path) -> list[str]:
    base = [sys.executable, "-m", "study_cli"]
    if kind == "run":
        return [*base, "run", "--participant", "1", "--simulated", "--protocol", str(protocol), "--data-dir", str(data)]
    return [*base, "simulate", "--protocol", str(protocol), "--data-dir", str(data), "--workers", "2"]


def complete(cmd: list[str]) -> float:
    """Run ``cmd`` to the end; a set that a killed run had already finished counts as complete.

    A kill can land after the run's last commit but before the process exits: the next `study run`
    then refuses the finished set (exit 2, "has completed"), which is the right answer, not a failure.
    """
    t0 = time.perf_counter()
    result = subprocess.run(cmd, cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if result.returncode != 0 and not (result.returncode == 2 and "has completed" in result.stderr):
        raise RuntimeError(f"{' '.join(cmd)} exited {result.returncode}:\n{result.stderr}")
    return time.perf_counter() - t0


def workers_of(pid: int) -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if parent == pid and b"spawn_main" in cmdline:
                out.add(int(entry.name))
    return out


def alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def kill_once(cmd: list[str], after: float) -> tuple[bool, int, float]:
    """Start ``cmd``, SIGKILL it ``after`` seconds in; (killed before it finished, orphans left 5 s later,
    seconds it ran)."""
    started = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = started + after
    workers: set[int] = set()
    while time.perf_counter() < deadline and proc.poll() is None:
        workers |= workers_of(proc.pid)
        time.sleep(0.02)
    if proc.poll() is not None:
        return False, 0, time.perf_counter() - started
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    ran = time.perf_counter() - started
    end = time.perf_counter() + 5
    while any(alive(w) for w in workers) and time.perf_counter() < end:
        time.sleep(0.05)
    orphans = [w for w in workers if alive(w)]
    for w in orphans:
        os.kill(w, signal.SIGKILL)
    return True, len(orphans), ran


def check_store(data: Path) -> tuple[bool, int]:
    """(integrity check ok, rows left 'running' in sessions and episodes)."""
    db = sqlite3.connect(f"file:{data / 'study.db'}?mode=ro", uri=True)
    try:
        ok = db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        running = sum(db.execute(f"SELECT COUNT(*) FROM {t} WHERE status = 'running'").fetchone()[0]
                      for t in ("sessions", "episodes"))
    finally:
        db.close()
    return ok, running


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("kill_soak.json"))
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    tmp = Path(tempfile.mkdtemp(prefix="kill-soak-"))
    protocol = tiny_protocol(tmp)
    reference, duration = {}, {}
    for kind in ("run", "simulate"):
        duration[kind] = complete(command(kind, protocol, tmp / f"reference-{kind}"))
        reference[kind] = common.data_digests(tmp / f"reference-{kind}")
        print(f"uninterrupted {kind}: {duration[kind]:.1f} s", flush=True)
    results = []
    trial = 0
    while trial < args.trials or (sum(r["kills"] for r in results) < MIN_KILLS and trial < 3 * args.trials):
        kind = ("run", "simulate")[trial % 2]
        data = tmp / f"trial-{trial:03d}"
        cmd = command(kind, protocol, data)
        kills = orphans = 0
        for attempt in range(int(rng.integers(1, 4))):
            killed, left, ran = kill_once(cmd, float(rng.uniform(0.3, duration[kind])))
            kills += killed
            orphans += left
            if not killed:
                if attempt == 0:  # a whole run finished sooner than the estimate: the machine got faster
                    duration[kind] = ran
                break
        complete(cmd)
        digests = common.data_digests(data)
        differing = sorted(t for t in reference[kind] if digests.get(t) != reference[kind][t])
        ok, running = check_store(data)
        results.append({"trial": trial, "command": kind, "kills": kills, "differing": differing,
                        "integrity_ok": ok, "running_left": running, "orphans": orphans})
        print(f"trial {trial:3d} {kind:<8} kills {kills}: "
              f"{'same data' if not differing else 'DIFFERENT ' + ', '.join(differing)}"
              f"{'' if ok else ', INTEGRITY FAILED'}{f', {orphans} orphans' if orphans else ''}", flush=True)
        trial += 1
    rows = []
    for kind in ("run", "simulate"):
        mine = [r for r in results if r["command"] == kind]
        rows.append([kind, len(mine), sum(r["kills"] for r in mine), sum(bool(r["differing"]) for r in mine),
                     sum(not r["integrity_ok"] for r in mine), sum(r["running_left"] for r in mine),
                     sum(r["orphans"] for r in mine)])
    print()
    print(common.table(["command", "trials", "SIGKILLs", "trials with differing tables", "integrity failures",
                        "rows left running", "orphaned workers"], rows))
    total_kills = sum(r["kills"] for r in results)
    bars = [common.Bar(f"{total_kills} SIGKILLs >= {MIN_KILLS}", total_kills >= MIN_KILLS),
            common.Bar("every resumed run stores the uninterrupted data", not any(r["differing"] for r in results)),
            common.Bar("SQLite integrity check clean", all(r["integrity_ok"] for r in results)),
            common.Bar("no session or episode left running", not any(r["running_left"] for r in results)),
            common.Bar("no orphaned worker", not any(r["orphans"] for r in results))]
    print()
    code = common.exit_code(bars)
    common.write_json(args.out, {"trials": len(results), "seed": args.seed, "durations_s": duration,
                                 "results": results, "bars": [{"text": b.text, "met": b.met} for b in bars]})
    return code


if __name__ == "__main__":
    sys.exit(main())
