"""How long one TIPS step takes, per task, against the raw environment step.

Measures p50/p99 of (a) one inverse-dynamics call at the task's N_a, (b) one full TIPS step with
feedback (action choice + immediate + replay updates), (c) one step without feedback, (d) the raw
``env.step``. Bar: (b) p99 <= 3 ms on every task at its default settings, single torch thread.

    python -m benchmarks.latency [--reps 1000] [--tasks cartpole,reacher,lunarlander]

Exits 1 when a bar fails.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks import common
from tips.agents import TipsAgent
from tips.feedback import NO_FEEDBACK, Feedback
from tips.tasks import TASKS, get_task

BAR_MS = 3.0


def timed(fn, reps: int) -> np.ndarray:
    out = np.empty(reps)
    for i in range(reps):
        t0 = time.perf_counter()
        fn(i)
        out[i] = time.perf_counter() - t0
    return out * 1000.0


def measure(name: str, reps: int) -> dict[str, float]:
    task = get_task(name)
    agent = TipsAgent(task, seed=0)
    env = task.make_env()
    agent.prepare(env)
    rng = np.random.default_rng(0)
    states = agent.dynamics.experience.all()["obs"]
    states = states[rng.integers(0, len(states), size=reps)]
    signs = rng.integers(-1, 2, size=(reps, task.n_features)).astype(np.int8)
    for i in range(2 * task.policy_batch):  # D holds a batch, so replay updates run
        agent.act(states[i % reps], Feedback(h=signs[i % reps]))
    results = {
        "inverse_dynamics": timed(lambda i: agent.dynamics.choose_action(states[i], signs[i]), reps),
        "step_with_feedback": timed(lambda i: agent.act(states[i], Feedback(h=signs[i])), reps),
        "step_without_feedback": timed(lambda i: agent.act(states[i], NO_FEEDBACK), reps),
    }
    env.reset(seed=0)

    def env_step(i: int) -> None:
        *_, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset(seed=i)

    results["env_step"] = timed(env_step, reps)
    return {f"{k}_{q}": float(np.percentile(v, p)) for k, v in results.items()
            for q, p in (("p50", 50), ("p99", 99))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reps", type=int, default=1000)
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("latency.json"))
    args = parser.parse_args()
    common.single_thread()
    rows, payload = [], {}
    for name in args.tasks.split(","):
        m = measure(name, args.reps)
        payload[name] = m
        rows.append([name, get_task(name).n_action_samples,
                     *(f"{m[k + '_p50']:.2f} / {m[k + '_p99']:.2f}" for k in
                       ("inverse_dynamics", "step_with_feedback", "step_without_feedback", "env_step")),
                     "yes" if m["step_with_feedback_p99"] <= BAR_MS else "NO"])
    print(common.table(["task", "N_a", "(a) inverse dynamics ms p50/p99", "(b) TIPS step + feedback",
                        "(c) step, no feedback", "(d) env.step", f"(b) p99 <= {BAR_MS:g} ms"], rows))
    bars = [common.Bar(f"{name}: TIPS step + feedback p99 {m['step_with_feedback_p99']:.2f} ms <= {BAR_MS:g} ms",
                       m["step_with_feedback_p99"] <= BAR_MS) for name, m in payload.items()]
    code = common.exit_code(bars)
    common.write_json(args.out, {"reps": args.reps, "bar_ms": BAR_MS, "tasks": payload})
    return code


if __name__ == "__main__":
    sys.exit(main())
