"""Robot fishing: which labels a 32-32 policy can learn the task from, with no teacher's imperfections.

A diagnostic beside `benchmarks.fishing` (whose taught TIPS policies land the ball in about a third of
the rollouts): the policy of the fishing task is cloned, DAgger-style, from labels given at the
states it visits, and evaluated on the same rollout seeds as there. Iteration 0 executes the labels
(the teacher's plan); later iterations execute the label with probability ``--beta`` and the policy
otherwise; after every iteration the policy takes ``--steps`` batch steps on all labels so far.
The label sources, from the same simulated person's plan (`tips.teachers.fishing.fishing_wanted`,
the task's default dead band and look-ahead, no reaction delay, lapses or flipped signs):

- oracle: the plan as joint-angle changes (`fishing_action`: damped least squares, 3 cm a step);
- TIPS, every state: the action TIPS labels for the plan's signs (the FDM's indirect inverse
  dynamics, e = 5 cm), a "stay" label (h = 0) wherever the plan keeps the arm still;
- TIPS, corrections and hold while moving: the simulated teacher's rule: no label where the plan
  keeps the arm still and the arm does not visibly move (the hold key only against motion);
- TIPS, corrections only: no label wherever the plan keeps the arm still.

What it can show: whether the labels TIPS makes can carry the task at all (not the teacher, not
the online update schedule), and which labels the task needs. It says nothing about people.

    python -m benchmarks.fishing_labels [--seeds 4] [--iterations 8] [--rollouts 5] [--steps 3000]
                                        [--beta 0.3] [--workers 2] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import common
from benchmarks.fishing import EVAL_SEED_BASE, evaluate
from tips.agents import make_agent
from tips.agents.base import PolicyLearner
from tips.tasks import get_task
from tips.teachers import TeacherParams
from tips.teachers.fishing import fishing_action, fishing_state_signs, fishing_wanted

SOURCES = {
    "oracle": "oracle (the plan as joint-angle changes)",
    "tips_all": "TIPS labels, every state (stay labels included)",
    "tips_hold": "TIPS labels, corrections and hold while moving",
    "tips_corrections": "TIPS labels, corrections only",
}
TRAIN_SEED_BASE = 1000


def labeler(source: str, tips: Any, params: TeacherParams) -> Callable[[np.ndarray], np.ndarray | None]:
    """The label ``source`` gives at a state (None: none there); ``tips``: a prepared TIPS agent (its FDM)."""
    look_ahead = params.look_ahead("fishing")
    bands = np.asarray(params.scaled_dead_bands("fishing", "state", tips.task.n_features))

    def label(obs: np.ndarray) -> np.ndarray | None:
        if source == "oracle":
            return fishing_action(obs, look_ahead, bands)
        if source == "tips_hold":
            h = fishing_state_signs(obs, look_ahead, bands, params.hold_speed, params.hold_action, True)
        else:
            h, _ = fishing_wanted(obs, look_ahead, bands)
            if source == "tips_corrections" and not h.any():
                h = None
        return None if h is None else tips.dynamics.choose_action(obs, h)

    return label


def clone_run(job: tuple[str, int, int, int, int, float, int, dict[str, Any]]) -> dict[str, Any]:
    """One label source and seed: the landed share of the cloned policy after every iteration."""
    common.single_thread()
    source, seed, iterations, rollouts, steps, beta, evaluations, overrides = job
    task = get_task("fishing", **{"demo_buffer_size": 10_000_000, **overrides})  # every label is kept
    env = task.make_env()
    tips = make_agent("tips", task, seed)
    tips.prepare(env)  # its FDM (exploration and first fit) makes the TIPS labels
    rng = np.random.default_rng(seed)
    learner = PolicyLearner(task, seed + 1, rng)
    label = labeler(source, tips, TeacherParams())

    eval_envs = [task.make_env() for _ in range(evaluations)]
    eval_seeds = [EVAL_SEED_BASE + k for k in range(evaluations)]
    history = []
    t0 = time.perf_counter()
    for it in range(iterations):
        for k in range(rollouts):
            obs, _ = env.reset(seed=TRAIN_SEED_BASE + 100 * seed + it * rollouts + k)
            done = False
            while not done:
                wanted = label(obs)
                if wanted is not None:
                    learner.demos.append(obs=obs, action=wanted)
                act = wanted if wanted is not None and (it == 0 or rng.random() < beta) else learner.act(obs)
                obs, _, terminated, truncated, _ = env.step(act)
                done = terminated or truncated
        learner.update_replay(steps)
        ev = evaluate(eval_envs, eval_seeds, learner.act)
        history.append({"iteration": it, "labels": len(learner.demos), "landed": float(np.mean(ev.landed)),
                        "return": float(np.mean(ev.returns))})
    for e in [env, *eval_envs]:
        e.close()
    return {"source": source, "seed": seed, "history": history, "seconds": time.perf_counter() - t0}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--rollouts", type=int, default=5, help="training rollouts per iteration")
    parser.add_argument("--steps", type=int, default=3000, help="policy batch steps after every iteration")
    parser.add_argument("--beta", type=float, default=0.3, help="P(the label is executed) after iteration 0")
    parser.add_argument("--evaluations", type=int, default=10, help="evaluation rollouts (benchmarks.fishing's seeds)")
    parser.add_argument("--sources", default=",".join(SOURCES), help=f"comma-separated: {', '.join(SOURCES)}")
    parser.add_argument("--error-constant", type=float, help="TIPS labels' e in m (the task's: 0.05)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("fishing_labels.json"))
    args = parser.parse_args()
    if min(args.seeds, args.iterations, args.rollouts, args.evaluations) < 1 or not 0 <= args.beta <= 1:
        parser.error("--seeds, --iterations, --rollouts, --evaluations must be at least 1 and --beta in [0, 1]")
    sources = [s for s in args.sources.split(",") if s]
    if not sources or any(s not in SOURCES for s in sources):
        parser.error(f"--sources: comma-separated names from {', '.join(SOURCES)}")
    overrides = {} if args.error_constant is None else {"error_constant": args.error_constant}
    jobs = [(s, seed, args.iterations, args.rollouts, args.steps, args.beta, args.evaluations, overrides)
            for s in sources for seed in range(args.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        runs = list(pool.map(clone_run, jobs))
    headers = ["labels", "seed", *(f"landed it {i}" for i in range(args.iterations)), "labels kept", "s"]
    rows = [[SOURCES[r["source"]], str(r["seed"]), *(f"{h['landed']:.0%}" for h in r["history"]),
             str(r["history"][-1]["labels"]), f"{r['seconds']:.0f}"] for r in runs]
    print(common.table(headers, rows))
    half = args.iterations // 2
    summary = []
    for s in sources:
        name = SOURCES[s]
        mine = [r for r in runs if r["source"] == s]
        late = [h["landed"] for r in mine for h in r["history"][half:]]
        summary.append([name, f"{np.mean(late):.0%}", str(len(late))])
    print()
    print(common.table(["labels", f"landed, mean over iterations {half}-{args.iterations - 1} and seeds",
                        "evaluations"], summary))
    print(f"total {time.perf_counter() - t0:.0f} s with {args.workers} workers")
    common.write_json(args.out, {"args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
                                 "eval_seeds": [EVAL_SEED_BASE + k for k in range(args.evaluations)],
                                 "tables": {"runs": {"headers": headers, "rows": rows},
                                            "summary": {"rows": summary}},
                                 "runs": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
