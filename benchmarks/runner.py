"""What the runner and the store cost, and how long a whole simulated study takes on each executor.

1. ``study simulate`` (the real CLI) of the whole protocol into a fresh data directory, once per
   executor (default: the process pool and Ray, on a real Ray head started here on loopback with as
   many CPUs as workers) and worker count (default 1 and 2);
2. side by side, set after set: each set run by the runner (the function a pool worker runs, in
   this process, on one study store) and the same work without runner or store (for every
   condition the same agent, simulated teacher, environment seeds and number of episodes, read
   from the first run, with the policy evaluations, but no SQLite, no checkpoints, no progress),
   one right after the other, the runner first on every other set and repeat, after an untimed
   warm-up of both (one episode per condition of each task's first set); the bare returns are
   checked against the stored ones, so both did exactly the same work. Measured next to each
   other, the two see the same machine: a slower or faster stretch of it (on these shared machines
   the same work varies by 5-40 % over minutes) falls on both. The pair runs ``--repeats`` times
   (each runner repeat on a store of its own) and each side's fastest run of a set counts, as
   timeit takes the fastest: a slower repeat measures what else the machine was doing, and the
   runner's own costs (SQLite, checkpoints, fsync) are in every one of its repeats;
3. ratio runner / bare (bar: at most 1.05): the runner's sets plus what ``study simulate`` costs
   around them (its wall time with one worker less the time its sets took, from the store's
   attempt times: start-up, checks, pool, finish), over the bare sets plus what a process that
   replays them bare needs before its first set (Python, the imports of the replay, the protocol:
   a fresh interpreter's wall time, median of 3), so that both sides pay for starting a process;
   also that ratio without the bare start, and each whole CLI run over the bare sets, measured
   minutes apart (not bars); and a 95 % interval of the bar's ratio over the sets (a paired
   bootstrap within each task), which says how much of a difference from the bar the sets'
   spread can explain. Database size per set; bar: the whole
   study in at most 150 s on 2 workers of the process pool (set for the earlier teachers,
   ``--profile oracle``; the calibrated ones teach Reacher and LunarLander to the 50-episode cap);
4. every run's stored data (every table without clock columns) equal to the first one's, the
   side-by-side store's too.

    python -m benchmarks.runner [--protocol protocols/tips-corl2020.yaml] [--profile keep|oracle|FILE] [--workers 1,2]
                                [--executors process,ray] [--runs process:1,process:2,ray:2] [--repeats 2]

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
import pandas as pd

from benchmarks import common
from study import design
from study.participants import EpisodeSummary, StepView
from study.protocol import Protocol, load_protocol
from study.session import condition_info
from study.simulation import simulate_in_worker, simulated_participant
from study.store import PRACTICE, Store
from study.tables import load_tables
from tips.agents import make_agent
from tips.dynamics import explore_once
from tips.lean_step import step_of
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


BARE_IMPORTS = ("from study import design; from study.participants import EpisodeSummary, StepView; "
                "from study.protocol import load_protocol; from study.session import condition_info; "
                "from study.simulation import simulated_participant; from tips.agents import make_agent; "
                "from tips.dynamics import explore_once; from tips.rollout import Evaluator")


def bare_start_seconds(protocol: Path, repeats: int = 3) -> float:
    """Wall seconds a fresh interpreter takes to import what the bare replay uses and load the
    protocol (median of ``repeats``): the bare side's share of starting a process."""
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    took = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", f"{BARE_IMPORTS}; load_protocol({str(protocol)!r})"], cwd=ROOT,
                       env=env, check=True)
        took.append(time.perf_counter() - t0)
    return float(np.median(took))


def ratio_interval(per_set: list[tuple[str, float, float]], runner_extra: float, bare_extra: float,
                   resamples: int = 4000, seed: int = 0) -> tuple[float, float]:
    """95 % interval of (runner sets + ``runner_extra``) / (bare sets + ``bare_extra``): sets resampled
    with replacement within each task (the study's mix kept), paired (a set's runner and bare together)."""
    runner = np.array([r for _, r, _ in per_set])
    bare = np.array([b for _, _, b in per_set])
    strata = [np.flatnonzero([t == task for t, _, _ in per_set]) for task in dict.fromkeys(t for t, _, _ in per_set)]
    rng = np.random.default_rng(seed)
    ratios = []
    for _ in range(resamples):
        pick = np.concatenate([rng.choice(members, size=len(members)) for members in strata])
        ratios.append((runner[pick].sum() + runner_extra) / (bare[pick].sum() + bare_extra))
    low, high = np.percentile(ratios, [2.5, 97.5])
    return float(low), float(high)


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
        step = step_of(env)  # as the session steps it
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
                obs, r, term, trunc, _ = step(action)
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
    parser.add_argument("--profile", default="keep",
                        help="the simulated participants: 'keep' (the protocol's own), 'oracle' (the earlier "
                             "teachers, benchmarks.common.ORACLE_SIMULATED) or a profile file")
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--executors", default="process,ray", help="comma-separated: process, ray")
    parser.add_argument("--runs", help="instead of every executor x worker count: e.g. process:1,process:2,ray:2")
    parser.add_argument("--repeats", type=int, default=2,
                        help="runs of each set's runner/bare pair side by side; each side's fastest counts")
    parser.add_argument("--keep", type=Path, help="keep the data directories under this folder")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("runner.json"))
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, not {args.repeats}")
    common.single_thread()
    base = args.keep or Path(tempfile.mkdtemp(prefix="study-bench-"))
    if args.profile != "keep":
        profile = "oracle" if args.profile == "oracle" else Path(args.profile)
        args.protocol = common.with_profile(args.protocol, profile, base / "protocol")
    protocol = load_protocol(args.protocol)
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
    sides = [base / ("side-by-side" if r == 0 else f"side-by-side-{r + 1}") for r in range(args.repeats)]
    for side in sides:
        Store(side).close()  # as `study simulate` makes the store before its jobs
    warm_up(protocol, args.protocol, base / "warm-up", stored)
    per_set, repeat_times, steps, mismatches = [], [], 0, []
    for i, (pid, task) in enumerate(protocol.sets()):
        stored.setdefault((pid, task), {}).setdefault(PRACTICE, [])
        took: dict[str, list[float]] = {"runner": [], "bare": []}
        for r, side in enumerate(sides):
            order = ("runner", "bare") if (i + r) % 2 == 0 else ("bare", "runner")
            for what in order:
                t0 = time.perf_counter()
                if what == "runner":
                    simulate_in_worker(str(args.protocol), str(side), pid, task, None, False)
                else:
                    s, m = bare_participant(protocol, pid, stored[(pid, task)], task)
                    if r == 0:
                        steps, mismatches = steps + s, mismatches + m
                took[what].append(time.perf_counter() - t0)
        per_set.append((task, min(took["runner"]), min(took["bare"])))
        repeat_times.append({"task": task, "participant": pid, **took})
    runner_sets = sum(r for _, r, _ in per_set)
    bare = sum(b for _, _, b in per_set)
    reference = common.data_digests(first)
    same = {k: common.data_digests(base / f"{k[0]}-workers-{k[1]}") == reference for k in timings}
    same_side = all(common.data_digests(side) == reference for side in sides)
    size = (first / "study.db").stat().st_size
    checkpoints = sum(p.stat().st_size for p in (first / "checkpoints").rglob("*") if p.is_file())
    n = len(protocol.sets())
    label = f"{first_key[0]}, {first_key[1]} worker{'s' if first_key[1] > 1 else ''}"
    rows = [[f"study simulate, {e}, {w} worker{'s' if w > 1 else ''}", f"{t:.1f}", f"{t / bare:.3f}",
             "yes" if same[(e, w)] else "NO"] for (e, w), t in timings.items()]
    rows.append(["bare agent + teacher + env steps, 1 process (side by side)", f"{bare:.1f}", "1.000", ""])
    print()
    print(common.table(["run", "wall s", "ratio to bare", f"data equal to {label}"], rows))
    around = None
    bare_start = bare_start_seconds(args.protocol)
    if ("process", 1) in timings:
        spans = set_seconds(base / "process-workers-1")
        around = timings[("process", 1)] - spans
        print(f"\nstudy simulate, process, 1 worker: its {n} sets took {spans:.1f} s of its "
              f"{timings[('process', 1)]:.1f} s (start-up, checks, pool and finish: {around:.1f} s); "
              f"a bare replay's process start (interpreter, imports, protocol): {bare_start:.1f} s")
    ratio = None if around is None else (runner_sets + around) / (bare + bare_start)
    by_task = pd.DataFrame(per_set, columns=["task", "runner", "bare"]).groupby("task", sort=False).sum()
    side_rows = [[task, f"{r.runner:.1f}", f"{r.bare:.1f}", f"{r.runner / r.bare:.3f}"]
                 for task, r in by_task.iterrows()]
    side_rows.append(["all sets", f"{runner_sets:.1f}", f"{bare:.1f}", f"{runner_sets / bare:.3f}"])
    if around is not None:
        side_rows.append(["all sets + study simulate around them", f"{runner_sets + around:.1f}", f"{bare:.1f}",
                          f"{(runner_sets + around) / bare:.3f}"])
        side_rows.append(["the same, bare + its process start", f"{runner_sets + around:.1f}",
                          f"{bare + bare_start:.1f}", f"**{ratio:.3f}**"])
    print(f"\nside by side, set after set, {args.repeats} time(s), each side's fastest of them "
          "(runner: the pool job in this process, on one store per repeat):")
    print(common.table(["sets", "runner s", "bare s", "runner / bare"], side_rows))
    interval = None
    if around is not None:
        interval = ratio_interval(per_set, around, bare_start)
        print(f"the bar's ratio, 95 % interval over sets (paired, resampled within each task, 4000 times): "
              f"{interval[0]:.3f}-{interval[1]:.3f}: how far the sets' spread alone can move it")
    print(f"\n{n} sets, {steps} steps ({n_steps_db} stored), "
          f"database {size / 1e6:.1f} MB ({size / n / 1e6:.2f} MB per set), "
          f"checkpoints kept {checkpoints / 1e6:.1f} MB")
    bars = [common.Bar(f"bare replay reproduces every stored return ({len(mismatches)} mismatches: "
                       f"{', '.join(mismatches) or 'none'})", not mismatches)]
    bars += [common.Bar(f"{e} with {w} workers stores the same data as {label}", same[(e, w)])
             for e, w in timings if (e, w) != first_key]
    bars.append(common.Bar(f"the side-by-side runner stores the same data as {label} (every repeat)", same_side))
    if ratio is not None:
        bars.append(common.Bar(f"runner (its sets + study simulate around them) / bare (its sets + its process "
                               f"start) = {ratio:.4f} <= {GOAL}", ratio <= GOAL))
    if ("process", 2) in timings:
        wall = timings[("process", 2)]
        bars.append(common.Bar(f"whole study on 2 workers (process pool, profile {protocol.simulated.profile}) "
                               f"{wall:.0f} s <= {WALL_GOAL_S:.0f} s",
                               wall <= WALL_GOAL_S))
    print()
    code = common.exit_code(bars)
    common.write_json(args.out, {"protocol": str(args.protocol), "profile": protocol.simulated.profile,
                                 "sets": n, "steps": steps,
                                 "simulate_seconds": {f"{e}-{w}": t for (e, w), t in timings.items()},
                                 "bare_seconds": bare, "runner_set_seconds": runner_sets,
                                 "simulate_around_sets_seconds": around, "bare_start_seconds": bare_start,
                                 "ratio_without_bare_start": None if around is None else (runner_sets + around) / bare,
                                 "per_set": [{"task": t, "runner": r, "bare": b} for t, r, b in per_set],
                                 "repeats": args.repeats, "per_set_repeats": repeat_times,
                                 "ratio": ratio, "ratio_interval_95": interval,
                                 "whole_run_ratio_1_worker": timings.get(("process", 1), float("nan")) / bare,
                                 "db_bytes": size, "db_bytes_per_set": size / n,
                                 "checkpoint_bytes": checkpoints, "mismatches": mismatches,
                                 "same_data": {f"{e}-{w}": v for (e, w), v in same.items()},
                                 "same_data_side_by_side": same_side,
                                 "bars": [{"text": b.text, "met": b.met} for b in bars]})
    return code


def warm_up(protocol: Protocol, protocol_path: Path, scratch: Path,
            stored: dict[tuple[int, str], dict[str, list[float]]]) -> None:
    """One episode per condition of each task's first set through both paths, untimed: the process's
    first-time costs (imports, environment and kernel set-up) then fall on neither timed path."""
    firsts = {task: pid for pid, task in reversed(protocol.sets())}
    for task, pid in firsts.items():
        simulate_in_worker(str(protocol_path), str(scratch), pid, task, 1, False)
        bare_participant(protocol, pid, {c: r[:1] for c, r in stored[(pid, task)].items()}, task)


def set_seconds(data_dir: Path) -> float:
    """The seconds the sets of a run took, summed: each attempt from its start to its end."""
    attempts = load_tables(data_dir)["attempts"]
    started = pd.to_datetime(attempts["started"], utc=True, format="ISO8601")
    ended = pd.to_datetime(attempts["ended"], utc=True, format="ISO8601")
    return float((ended - started).dt.total_seconds().sum())


if __name__ == "__main__":
    sys.exit(main())
