"""What the runner and the store cost, and how long a whole simulated study takes on each executor.

1. ``study simulate`` (the real CLI) of the whole protocol into a fresh data directory, once per
   executor (default: the process pool and Ray, on a real Ray head started here on loopback with as
   many CPUs as workers) and worker count (default 1 and 2);
2. the same work without runner or store, in one process: for every set and condition the same
   agent, simulated teacher, environment seeds and number of episodes (read from the first run),
   with the policy evaluations, but no SQLite, no checkpoints, no progress; the bare returns are
   checked against the stored ones, so both did exactly the same work;
3. ratio runner / bare with one worker on the process pool (bar: at most 1.05), and database size
   per set; bar: the whole study in at most 150 s on 2 workers of the process pool;
4. every run's stored data (every table without clock columns) equal to the first one's.

    python -m benchmarks.runner [--protocol protocols/tips-corl2020.yaml] [--workers 1,2]
                                [--executors process,ray] [--runs process:1,process:2,ray:2]

Exits 1 when a bar fails: the ratio, the wall time, equal data for every run, the replay matching
the store. Timings depend on the machine (and on whatever else runs on it).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import common
from study import design
from study.participants import EpisodeSummary, StepView
from study.protocol import load_protocol
from study.session import condition_info
from study.simulation import simulated_participant
from study.store import PRACTICE
from study.tables import load_tables
from tips.agents import make_agent
from tips.dynamics import explore_once
from tips.rollout import Evaluator

ROOT = Path(__file__).resolve().parents[1]
GOAL = 1.05
WALL_GOAL_S = 150.0


def simulate(protocol: Path, data_dir: Path, workers: int, executor: str = "process") -> float:
    """Wall seconds of the real ``study simulate`` (Ray: on a head of ``workers`` CPUs started here)."""
    args = [sys.executable, "-m", "study_cli", "simulate", "--protocol", str(protocol), "--data-dir", str(data_dir),
            "--workers", str(workers), "--executor", executor]
    with common.LocalRayHead(workers) if executor == "ray" else contextlib.nullcontext() as head:
        env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", **(head.env if head else common.LOOPBACK))
        t0 = time.perf_counter()
        subprocess.run(args + (["--address", head.address] if head else []), cwd=ROOT, env=env, check=True,
                       stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def bare_participant(protocol, pid: int, stored: dict[str, list[float]], task_name: str | None = None
                     ) -> tuple[int, list[str]]:
    """Replay one set's work without the runner; return the step count and any mismatches."""
    a = design.assign(protocol, pid, task_name)
    task = protocol.make_task(pid, task_name)
    participant = simulated_participant(protocol, pid, a.task)
    blocks = ([(None, -1)] if protocol.episodes.practice else []) + [
        (protocol.condition(c), i) for i, c in enumerate(a.conditions)]
    steps, mismatches = 0, []
    explored = None
    for condition, position in blocks:
        info = condition_info(protocol, pid, task, condition, position, protocol.episodes.max_per_condition)
        agent = make_agent(info.method, task, design.agent_seed(a.seed, info.condition))
        env = task.make_env()
        participant.begin_condition(info)
        if agent.explores and explored is None:  # one exploration per set, as the session makes it
            explored = explore_once(task, design.exploration_seed(a.seed), env)
        agent.prepare(env, explored if agent.explores else None)
        evaluator = None
        if agent.learns and not info.practice:
            evaluator = Evaluator(task, design.evaluation_seeds(a.seed, protocol.episodes.evaluation_rollouts))
        returns = []
        for k in range(len(stored[info.condition])):
            seed = (design.practice_seed if info.practice else design.episode_seed)(a.seed, k)
            obs, _ = env.reset(seed=seed)
            participant.begin_episode(k, info.practice)
            last, total, t, done = None, 0.0, 0, False
            while not done:
                fb = participant.feedback(StepView(t, k, obs, task, last))
                action = agent.act(obs, fb)
                obs, r, term, trunc, _ = env.step(action)
                agent.observe(obs)
                total, last, t = total + float(r), action, t + 1
                done = term or trunc or fb.end_episode
            agent.end_episode()
            if evaluator is not None:
                evaluator.returns(agent.policy)
            participant.end_episode(EpisodeSummary(info.condition, k, info.practice, total, 0.0, t, 0.0, None, 0))
            returns.append(total)
            steps += t
        if not np.allclose(returns, stored[info.condition]):
            mismatches.append(f"participant {pid} ({a.task}) {info.condition}")
    return steps, mismatches


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--protocol", type=Path, default=ROOT / "protocols" / "tips-corl2020.yaml")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--executors", default="process,ray", help="comma-separated: process, ray")
    parser.add_argument("--runs", help="instead of every executor x worker count: e.g. process:1,process:2,ray:2")
    parser.add_argument("--keep", type=Path, help="keep the data directories under this folder")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("runner.json"))
    args = parser.parse_args()
    common.single_thread()
    protocol = load_protocol(args.protocol)
    base = args.keep or Path(tempfile.mkdtemp(prefix="study-bench-"))
    timings: dict[tuple[str, int], float] = {}
    runs = ([(e, int(w)) for e, w in (r.split(":") for r in args.runs.split(","))] if args.runs else
            [(e, int(w)) for e in args.executors.split(",") for w in args.workers.split(",")])
    for executor, w in runs:
        data = base / f"{executor}-workers-{w}"
        timings[(executor, w)] = simulate(args.protocol, data, w, executor)
        print(f"study simulate --executor {executor} --workers {w}: {timings[(executor, w)]:.1f} s", flush=True)
    first_key = next(iter(timings))
    first = base / f"{first_key[0]}-workers-{first_key[1]}"
    tables = load_tables(first)
    stored: dict[tuple[int, str], dict[str, list[float]]] = {}
    for r in tables["episodes"].sort_values(["participant", "task", "condition", "episode"]).to_dict("records"):
        stored.setdefault((r["participant"], r["task"]), {}).setdefault(r["condition"], []).append(r["return"])
    n_steps_db = len(tables["steps"])
    reference = common.data_digests(first)
    same = {k: common.data_digests(base / f"{k[0]}-workers-{k[1]}") == reference for k in timings}
    t0 = time.perf_counter()
    steps, mismatches = 0, []
    for pid, task in protocol.sets():
        stored.setdefault((pid, task), {}).setdefault(PRACTICE, [])
        s, m = bare_participant(protocol, pid, stored[(pid, task)], task)
        steps += s
        mismatches += m
    bare = time.perf_counter() - t0
    size = (first / "study.db").stat().st_size
    checkpoints = sum(p.stat().st_size for p in (first / "checkpoints").rglob("*") if p.is_file())
    n = len(protocol.sets())
    label = f"{first_key[0]}, {first_key[1]} worker{'s' if first_key[1] > 1 else ''}"
    rows = [[f"study simulate, {e}, {w} worker{'s' if w > 1 else ''}", f"{t:.1f}", f"{t / bare:.3f}",
             "yes" if same[(e, w)] else "NO"] for (e, w), t in timings.items()]
    rows.append(["bare agent + teacher + env steps, 1 process", f"{bare:.1f}", "1.000", ""])
    print()
    print(common.table(["run", "wall s", "ratio to bare", f"data equal to {label}"], rows))
    print(f"\n{n} sets, {steps} steps ({n_steps_db} stored), "
          f"database {size / 1e6:.1f} MB ({size / n / 1e6:.2f} MB per set), "
          f"checkpoints kept {checkpoints / 1e6:.1f} MB")
    bars = [common.Bar(f"bare replay reproduces every stored return ({len(mismatches)} mismatches: "
                       f"{', '.join(mismatches) or 'none'})", not mismatches)]
    bars += [common.Bar(f"{e} with {w} workers stores the same data as {label}", same[(e, w)])
             for e, w in timings if (e, w) != first_key]
    if ("process", 1) in timings:
        ratio = timings[("process", 1)] / bare
        bars.append(common.Bar(f"process pool, 1 worker / bare = {ratio:.3f} <= {GOAL}", ratio <= GOAL))
    if ("process", 2) in timings:
        wall = timings[("process", 2)]
        bars.append(common.Bar(f"whole study on 2 workers (process pool) {wall:.0f} s <= {WALL_GOAL_S:.0f} s",
                               wall <= WALL_GOAL_S))
    print()
    code = common.exit_code(bars)
    common.write_json(args.out, {"protocol": str(args.protocol), "sets": n, "steps": steps,
                                 "simulate_seconds": {f"{e}-{w}": t for (e, w), t in timings.items()},
                                 "bare_seconds": bare,
                                 "ratio_1_worker": timings.get(("process", 1), float("nan")) / bare,
                                 "db_bytes": size, "db_bytes_per_set": size / n,
                                 "checkpoint_bytes": checkpoints, "mismatches": mismatches,
                                 "same_data": {f"{e}-{w}": v for (e, w), v in same.items()},
                                 "bars": [{"text": b.text, "met": b.met} for b in bars]})
    return code


if __name__ == "__main__":
    sys.exit(main())
