"""Learning with simulated teachers: TIPS and D-COACH on the three tasks.

For each task and method, ``--seeds`` runs, each to the teacher's own stop (or ``--episodes``).
The teachers are the simulated participants of ``--protocol`` (default protocols/tips-corl2020.yaml:
the profile calibrated on people; run k is the k-th participant of the task's group, with that
person's teacher in the method's feedback space), or, with ``--oracle``, today's default teacher
(the same teacher quality for both methods; the expert controller behind the action-space keys).
After every episode the policy alone is evaluated on 10 fixed seeds. The table shows the
normalised evaluation return after episodes 5, 10, 20 and 50 (mean over seeds, [min, max]), the
feedback rate and the episodes used. A run that stopped earlier keeps its last evaluation: such a
cell is marked "(n carried)", n being how many of the seeds' values were carried forward from the
episode where their teacher stopped, not measured at that episode.

"Episodes used" are the episodes actually run; the people's figures (the 2020 participants of
``--legacy``, when the folder is there) stand beside: episodes taught (median, range) and the final
normalised evaluation (mean ± sd, n). With the calibrated profile these are held-out predictions,
reported as they come.

Bars (with ``--oracle`` only: they are the learning-quality bars of the default teacher): TIPS
CartPole reaches >= 195 within 20 episodes for >= 7 of 8 seeds; TIPS Reacher reaches >= 0.8
normalised within 50 episodes for >= 6 of 8 and holds >= 0.7 at episode 50 for >= 6.

    python -m benchmarks.learning [--tasks ...] [--methods tips,dcoach] [--seeds 8] [--episodes 50]
                                  [--workers 2] [--set FIELD=VALUE] [--quick] [--oracle] [--protocol P]

Exits 1 when a bar fails.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import common
from tips.rollout import teach
from tips.tasks import TASKS, get_task

EVAL_SEEDS = tuple(range(10_000, 10_010))
CHECKPOINTS = (5, 10, 20, 50)


ROOT = Path(__file__).resolve().parents[1]


PAPER_TASKS = ("cartpole", "reacher", "lunarlander")


def protocol_tasks(protocol_path: Path) -> list[str]:
    """The protocol's tasks, in its order."""
    from study.protocol import load_protocol

    return list(dict.fromkeys(g.task for g in load_protocol(protocol_path).tasks))


def teacher_of(protocol_path: str | None, name: str, method: str, seed: int) -> Any:
    """The teacher of run ``seed``: the protocol's ``seed``-th participant of the task (None: the default)."""
    if protocol_path is None:
        return None
    from study import design
    from study.protocol import load_protocol
    from tips.agents import get_method

    protocol = load_protocol(protocol_path)
    group = next(i for i, g in enumerate(protocol.tasks) if g.task == name)
    ids = protocol.group_ids(group)
    pid = ids[seed % len(ids)]
    return protocol.teacher_params(pid, design.participant_seed(protocol.seed, pid), name,
                                   get_method(method).space)


def run(job: tuple[str, str, int, int, dict, str | None]) -> dict:
    common.single_thread()
    name, method, seed, episodes, overrides, protocol_path = job
    t0 = time.perf_counter()
    history = teach(get_task(name, **overrides), method, seed, episodes, EVAL_SEEDS,
                    teacher_of(protocol_path, name, method, seed))
    return {"task": name, "method": method, "seed": seed, "seconds": time.perf_counter() - t0,
            "episodes": [dataclasses.asdict(e) for e in history]}


def curve(result: dict, episodes: int) -> np.ndarray:
    """Evaluation return after each episode 1..episodes, the last one carried forward."""
    evals = [e["evaluation"] for e in result["episodes"]]
    return np.array(evals + [evals[-1]] * (episodes - len(evals)))


def carried(runs: list[dict], k: int) -> str:
    """' (n carried)' when n runs stopped before episode k, so their value there is carried forward."""
    n = sum(len(r["episodes"]) < k for r in runs)
    return f" ({n} carried)" if n else ""


def people_figures(legacy: Path) -> dict[tuple[str, str], tuple[str, str]]:
    """(task, method) -> (episodes taught "median (min-max)", final evaluation "mean ± sd (n)") of the
    people in ``legacy``; {} when the folder is not there."""
    if not legacy.is_dir():
        return {}
    import tempfile

    from analysis.calibration.compare import cell
    from analysis.load import load_study
    from analysis.metrics import episode_metrics
    from study.importers.tips2020 import import_tips2020

    with tempfile.TemporaryDirectory() as tmp:
        import_tips2020(legacy, Path(tmp) / "people")
        e = episode_metrics(load_study(Path(tmp) / "people"))
    out = {}
    for (task, method), g in e[e["method"].isin(["tips", "dcoach"])].groupby(["task", "method"]):
        used = g.groupby("participant")["episode"].max()
        final = g.sort_values("episode").groupby("participant")["eval_normalised"].last().dropna()
        out[(task, method)] = (f"{used.median():.0f} ({used.min()}-{used.max()})",
                               cell(final.mean(), final.std(ddof=1) if len(final) > 1 else float("nan"), len(final)))
    return out


def summarise(results: list[dict], episodes: int, people: dict | None = None,
              with_bars: bool = True) -> tuple[list[list[str]], list[common.Bar]]:
    rows, bars = [], []
    people = people or {}
    for name in dict.fromkeys(r["task"] for r in results):
        task = TASKS[name]
        for method in dict.fromkeys(r["method"] for r in results if r["task"] == name):
            runs = [r for r in results if r["task"] == name and r["method"] == method]
            curves = np.stack([task.normalise_return(curve(r, episodes)) for r in runs])
            cells = []
            for k in CHECKPOINTS:
                if k <= episodes:
                    v = curves[:, k - 1]
                    cells.append(f"{v.mean():.2f} [{v.min():.2f}, {v.max():.2f}]{carried(runs, k)}")
            rates = [np.mean([e["feedback_rate"] for e in r["episodes"]]) for r in runs]
            first = [r["episodes"][0]["feedback_rate"] for r in runs]
            used = [len(r["episodes"]) for r in runs]
            secs = np.mean([r["seconds"] for r in runs])
            finals = np.array([task.normalise_return(r["episodes"][-1]["evaluation"]) for r in runs])
            taught, final = people.get((name, method), ("not available", "not available"))
            rows.append([name, method, *cells, f"{np.mean(first):.2f} -> {np.mean(rates):.2f}",
                         f"{np.median(used):.0f} ({min(used)}-{max(used)})", taught,
                         f"{finals.mean():.2f} ± {finals.std(ddof=1) if len(finals) > 1 else float('nan'):.2f} "
                         f"({len(finals)})", final, f"{secs:.0f}"])
            if not with_bars:
                continue
            raw = np.stack([curve(r, episodes) for r in runs])
            if (name, method) == ("cartpole", "tips"):
                k = min(20, episodes)
                n = int((raw[:, :k].max(1) >= 195).sum())
                bars.append(common.Bar(f"TIPS CartPole >= 195 within {k} episodes: {n}/{len(runs)} seeds (bar: 7/8)",
                                       n >= 7 * len(runs) / 8))
            if (name, method) == ("reacher", "tips"):
                reached = int((curves.max(1) >= 0.8).sum())
                held = int((curves[:, -1] >= 0.7).sum())
                ok = reached >= 6 * len(runs) / 8 and held >= 6 * len(runs) / 8
                bars.append(common.Bar(f"TIPS Reacher >= 0.8 within {episodes} episodes: {reached}/{len(runs)}, "
                                       f">= 0.7 at episode {episodes}{carried(runs, episodes)}: {held}/{len(runs)} "
                                       "(bar: 6/8 each)", ok))
    return rows, bars


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default=None,
                        help="comma-separated (default: the protocol's tasks; with --oracle: the paper's three)")
    parser.add_argument("--methods", default="tips,dcoach")
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="CartPole only, 2 seeds, 10 episodes")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="override a task field in every task, e.g. --set tie_tolerance=0.1")
    parser.add_argument("--protocol", type=Path, default=ROOT / "protocols" / "tips-corl2020.yaml",
                        help="whose simulated participants teach (default: the paper's, calibrated profile)")
    parser.add_argument("--oracle", action="store_true", help="today's default teacher instead (the bars apply)")
    parser.add_argument("--legacy", type=Path, default=common.legacy_2020(),
                        help="the 2020 participants, for the people's figures")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("learning.json"))
    args = parser.parse_args(argv)
    if args.quick:
        args.tasks, args.seeds, args.episodes = "cartpole", 2, 10
        if args.out == parser.get_default("out"):
            args.out = Path(__file__).with_name("learning-quick.json")
    overrides = {k: ast.literal_eval(v) for k, v in (item.split("=", 1) for item in args.set)}
    protocol_path = None if args.oracle else str(args.protocol)
    known = None if args.oracle else protocol_tasks(args.protocol)
    args.tasks = args.tasks or ",".join(known or PAPER_TASKS)
    for name in args.tasks.split(","):
        if name not in TASKS:
            parser.error(f"--tasks: unknown task {name!r}; allowed: {', '.join(TASKS)}")
        if known is not None and name not in known:
            parser.error(f"--tasks: {name!r} is not a task of {args.protocol} (its tasks: "
                         f"{', '.join(known)}); --oracle teaches any task")
    jobs = [(t, m, s, args.episodes, overrides, protocol_path) for t in args.tasks.split(",")
            for m in args.methods.split(",") for s in range(args.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = []
        for r in pool.map(run, jobs):
            results.append(r)
            print(f"  {r['task']:<12} {r['method']:<7} seed {r['seed']}: {len(r['episodes'])} episodes, "
                  f"{r['seconds']:.0f} s", flush=True)
    rows, bars = summarise(results, args.episodes, people_figures(args.legacy), with_bars=args.oracle)
    headers = ["task", "method", *(f"eval after ep {k}" for k in CHECKPOINTS if k <= args.episodes),
               "feedback rate (ep 1 -> mean)", "episodes used (median, range)", "people: episodes taught",
               "final eval", "people: final eval", "s per run"]
    print(f"teachers: {'the default teacher (oracle)' if args.oracle else f'{args.protocol.name} simulated profile'}"
          "; people: the 2020 participants (P1-P5)")
    print()
    print(common.table(headers, rows))
    code = common.exit_code(bars)
    print(f"total {time.perf_counter() - t0:.0f} s with {args.workers} workers")
    settings = {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}
    common.write_json(args.out, {"args": settings, "eval_seeds": EVAL_SEEDS,
                                 "summary": {"headers": headers, "rows": rows,
                                             "bars": [{"text": b.text, "met": b.met} for b in bars]},
                                 "runs": results})
    return code


if __name__ == "__main__":
    sys.exit(main())
