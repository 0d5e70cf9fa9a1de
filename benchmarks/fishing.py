"""Robot fishing: how fast the environment runs, and whether TIPS with a simulated teacher learns it.

Part 1, speed: environment steps per second (random actions, one environment, one core), the time of a
reset (it includes the random start motion) and of one rendered frame (MuJoCo, 480 x 360; the
participant page draws the task itself from the observation, so this is what a server-side picture
would cost).

Part 2, learning: ``--seeds`` runs of TIPS taught by the simulated state-space teacher with the
parameters of ``protocols/fishing.yaml`` (its ``simulated.teacher``; no per-participant variation), up
to ``--episodes`` episodes. After every episode the policy alone runs ``--rollouts`` evaluation
rollouts on fixed seeds; a rollout *lands* when the ball rests in the cup at its last step (the
environment's ``success`` there: in the cup, slower than 5 cm/s), so a ball that passes through the cup,
stops there for a moment or is lifted out again does not count; *rested* says it was resting in the cup
at some step (shown beside, not judged). A run whose teacher stopped (its plateau rule) keeps its last
evaluation for the later episodes: those values are carried forward, and marked so in the table ("*") and the JSON.

What the bar can mean: the same evaluation of reference policies on the same seeds, printed first:
the arm left still (does the start motion alone put the ball in the cup?), the oracle (the simulated
teacher's plan executed exactly: is the task possible?), and "straight to the cup" (the flange moved
3 cm a step straight toward the cup's centre at the lowest height, no waiting: how far a policy gets
without the timing the task asks for). Each seed's policy is also evaluated untrained, after the
exploration phase and before the first episode ("ep 0").

Bar: at least 5 of 8 seeds land the ball in >= 50 % of the evaluation rollouts after episode 90. The
script exits 1 when the bar fails, 2 when the run was too short to judge it (fewer than 90 episodes or
8 seeds: "partial"). Beside it, not judged: the same count after each episode of the run's second half,
since the landed shares jump from one episode to the next and one episode's count can pass or fail by luck.

    python -m benchmarks.fishing [--seeds 8] [--episodes 100] [--rollouts 10] [--workers 2]
                                 [--speed-steps 3000] [--skip-speed] [--skip-learning] [--out PATH]
                                 [--task FIELD=VALUE ...] [--teacher FIELD=VALUE ...]

``--task`` and ``--teacher`` try a variant (e.g. ``--task immediate_updates=0 --task replay_updates=2``);
a task field or teacher parameter that does not exist, or a bad value, is refused with its name.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from benchmarks import common
from study.protocol import load_protocol
from tips.agents import make_agent
from tips.envs.fishing import ACTION_LIMIT, MIN_EE_HEIGHT, scene
from tips.rollout import episode_seeds, run_episode
from tips.tasks import get_task
from tips.teachers import TeacherParams, make_teacher
from tips.teachers.fishing import fishing_action, jacobian

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = ROOT / "protocols" / "fishing.yaml"
EVAL_SEED_BASE = 20_000
BAR_EPISODE, BAR_SHARE, BAR_SEEDS, BAR_OF = 90, 0.5, 5, 8
CHECKPOINTS = (10, 30, 60, 90, 100)


# ------------------------------------------------------------------------------------------ speed


def speed(steps: int) -> dict[str, float | str]:
    """Steps per second, reset and frame times (ms) of the fishing environment."""
    task = get_task("fishing")
    env = task.make_env()
    rng = np.random.default_rng(0)
    resets = []
    t0 = time.perf_counter()
    env_time = 0.0
    n = 0
    while n < steps:
        r0 = time.perf_counter()
        env.reset(seed=n)
        resets.append(time.perf_counter() - r0)
        s0 = time.perf_counter()
        for _ in range(task.max_steps):
            env.step(rng.uniform(-0.3, 0.3, 3))
            n += 1
        env_time += time.perf_counter() - s0
    env.close()
    out: dict[str, float | str] = {"steps": n, "steps_per_s": n / env_time, "step_ms": 1000 * env_time / n,
                                   "reset_ms": 1000 * float(np.mean(resets)),
                                   "wall_s": time.perf_counter() - t0}
    try:
        env = task.make_env(render_mode="rgb_array")
        env.reset(seed=0)
        env.render()  # the first frame sets up the context
        frames = []
        for _ in range(50):
            env.step(rng.uniform(-0.3, 0.3, 3))
            f0 = time.perf_counter()
            env.render()
            frames.append(time.perf_counter() - f0)
        env.close()
        out |= {"frame_ms_mean": 1000 * float(np.mean(frames)), "frame_ms_p99": 1000 * float(np.percentile(frames, 99))}
    except Exception as exc:  # no OpenGL context here: say so, the rest stands
        out["frame_error"] = f"{type(exc).__name__}: {exc}"
    return out


# --------------------------------------------------------------------------------------- learning


@dataclasses.dataclass
class Evaluation:
    returns: list[float]
    landed: list[bool]  # resting in the cup at the last step
    rested: list[bool]  # resting in the cup at some step


def evaluate(envs: list[Any], seeds: list[int], policy: Any) -> Evaluation:
    """The policy alone on each seed, all rollouts in lock-step with batched actions."""
    obs = np.stack([env.reset(seed=s)[0] for env, s in zip(envs, seeds, strict=True)])
    n = len(envs)
    totals, landed, rested = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    alive = np.ones(n, dtype=bool)
    while alive.any():
        idx = np.flatnonzero(alive)
        actions = policy(obs[idx].astype(np.float32))
        for j, i in enumerate(idx):
            o, r, term, trunc, info = envs[i].step(actions[j])
            obs[i] = o
            totals[i] += float(r)
            rested[i] |= bool(info["success"])
            if term or trunc:
                alive[i] = False
                landed[i] = bool(info["success"])
    return Evaluation(totals.tolist(), landed.tolist(), rested.tolist())


def straight_to_cup(obs: np.ndarray) -> np.ndarray:
    """Reference policy: the flange 3 cm a step straight toward (cup centre, lowest height), never waiting."""
    goal = np.array((scene().cup_x, MIN_EE_HEIGHT + 0.02))
    q = np.asarray(obs, dtype=np.float64)[0:3]
    jac = jacobian(q)
    step = np.clip(goal - np.asarray(obs, dtype=np.float64)[10:12], -0.03, 0.03)
    dq = jac.T @ np.linalg.solve(jac @ jac.T + 0.05**2 * np.eye(2), step)
    return np.clip(dq, -ACTION_LIMIT, ACTION_LIMIT).astype(np.float32)


REFERENCES = {
    "arm left still (zero action)": lambda obs: np.zeros(3, dtype=np.float32),
    "oracle (the teacher's plan, exact)": fishing_action,
    "straight to the cup, no waiting": straight_to_cup,
}


def references(rollouts: int) -> list[dict[str, Any]]:
    """Each reference policy on the evaluation seeds."""
    task = get_task("fishing")
    envs = [task.make_env() for _ in range(rollouts)]
    seeds = [EVAL_SEED_BASE + k for k in range(rollouts)]
    out = []
    for name, act in REFERENCES.items():
        ev = evaluate(envs, seeds, lambda batch, act=act: np.stack([act(o) for o in batch]))
        out.append({"policy": name, "landed": float(np.mean(ev.landed)), "rested": float(np.mean(ev.rested)),
                    "return": float(np.mean(ev.returns))})
    for env in envs:
        env.close()
    return out


def teach_run(job: tuple[int, int, int, dict[str, Any], dict[str, Any]]) -> dict[str, Any]:
    """One seed: TIPS with the simulated state teacher, evaluated after every episode."""
    common.single_thread()
    seed, episodes, rollouts, teacher, overrides = job
    task = get_task("fishing", **overrides)
    t0 = time.perf_counter()
    agent = make_agent("tips", task, seed)
    params = TeacherParams.from_dict(teacher)
    teacher_ = make_teacher("state", task, params, seed)
    env = task.make_env()
    agent.prepare(env)
    eval_envs = [task.make_env() for _ in range(rollouts)]
    eval_seeds = [EVAL_SEED_BASE + k for k in range(rollouts)]
    untrained = evaluate(eval_envs, eval_seeds, agent.policy)
    history = []
    for k, env_seed in enumerate(episode_seeds(seed, episodes)):
        result = run_episode(env, agent, teacher_, env_seed)
        ev = evaluate(eval_envs, eval_seeds, agent.policy)
        history.append({"episode": k + 1, "return": result.episode_return, "feedback_rate": result.feedback_rate,
                         "eval_return": float(np.mean(ev.returns)), "landed": float(np.mean(ev.landed)),
                         "rested": float(np.mean(ev.rested)), "carried": False})
        if not teacher_.end_episode(result.episode_return):
            break
    for k in range(len(history), episodes):  # the teacher stopped: carry the last evaluation forward
        history.append({**history[-1], "episode": k + 1, "return": None, "feedback_rate": None, "carried": True})
    env.close()
    for e in eval_envs:
        e.close()
    return {"seed": seed, "seconds": time.perf_counter() - t0, "episodes": history,
            "untrained": {"landed": float(np.mean(untrained.landed)), "return": float(np.mean(untrained.returns))},
            "taught": sum(not h["carried"] for h in history)}


def settings(pairs: list[str], parser: argparse.ArgumentParser, option: str) -> dict[str, Any]:
    """``FIELD=VALUE`` pairs as a dict, each value read as YAML (``0.03``, ``[0.05, 0.04]``, ``true``)."""
    out = {}
    for pair in pairs:
        field, sep, value = pair.partition("=")
        if not sep or not field:
            parser.error(f"{option} {pair!r}: write FIELD=VALUE")
        out[field] = yaml.safe_load(value)
    return out


def rolling(values: list[float], window: int = 10) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    return np.array([v[max(0, i - window + 1):i + 1].mean() for i in range(len(v))])


def learning_tables(runs: list[dict[str, Any]], episodes: int) -> tuple[list[str], list[list[str]], list[str],
                                                                          list[list[str]]]:
    """Per seed: landed share at the checkpoints (carried values marked *), first episode >= 50 %;
    and per checkpoint the mean over seeds of the evaluation return (rolling 10) and feedback rate."""
    marks = sorted({k for k in CHECKPOINTS if k <= episodes} | {episodes})
    headers = ["seed", "episodes taught", "landed ep 0", *(f"landed ep {k}" for k in marks), "first ep >= 50 %",
               f"return ep {marks[-1]} (roll. 10)", "s"]
    rows = []
    for r in runs:
        h = r["episodes"]
        cells = [f"{h[k - 1]['landed']:.0%}{'*' if h[k - 1]['carried'] else ''}" for k in marks]
        first = next((e["episode"] for e in h if e["landed"] >= BAR_SHARE), None)
        roll = rolling([e["eval_return"] for e in h])
        rows.append([str(r["seed"]), str(r["taught"]), f"{r['untrained']['landed']:.0%}", *cells,
                     str(first) if first else "-", f"{roll[marks[-1] - 1]:.1f}", f"{r['seconds']:.0f}"])
    curve_headers = ["episode", "eval return (mean, roll. 10)", "landed (mean)", "rested at some step (mean)",
                     "feedback rate (mean, roll. 10)", "runs carried"]
    curve_rows = []
    for k in marks:
        roll = np.mean([rolling([e["eval_return"] for e in r["episodes"]])[k - 1] for r in runs])
        landed = np.mean([r["episodes"][k - 1]["landed"] for r in runs])
        rested = np.mean([r["episodes"][k - 1]["rested"] for r in runs])
        rates = [rolling([e["feedback_rate"] for e in r["episodes"] if not e["carried"]]) for r in runs]
        rate = np.mean([x[min(k, len(x)) - 1] for x in rates])
        carried = sum(r["episodes"][k - 1]["carried"] for r in runs)
        curve_rows.append([str(k), f"{roll:.1f}", f"{landed:.0%}", f"{rested:.0%}", f"{rate:.2f}", str(carried)])
    return headers, rows, curve_headers, curve_rows


def bar(runs: list[dict[str, Any]], episodes: int) -> tuple[str, common.Bar]:
    """(verdict, bar): PASS / FAIL, or PARTIAL (too few seeds or episodes to judge; the bar then reads unmet)."""
    at = min(episodes, BAR_EPISODE)
    ok = sum(r["episodes"][at - 1]["landed"] >= BAR_SHARE for r in runs)
    carried = sum(r["episodes"][at - 1]["carried"] for r in runs)
    text = (f"seeds landing the ball in >= {BAR_SHARE:.0%} of evaluation rollouts after episode {at}: {ok}/{len(runs)} "
            f"(bar: {BAR_SEEDS}/{BAR_OF} after episode {BAR_EPISODE}; {carried} of them carried forward)")
    if episodes < BAR_EPISODE or len(runs) < BAR_OF:
        return "PARTIAL", common.Bar(f"bar NOT JUDGED (PARTIAL run: {len(runs)} seeds x {episodes} episodes; it "
                                     f"needs {BAR_OF} x {BAR_EPISODE}): {text}", False)
    met = ok >= BAR_SEEDS * len(runs) / BAR_OF
    return ("PASS" if met else "FAIL"), common.Bar(text, met)


def bar_by_episode(runs: list[dict[str, Any]], episodes: int) -> dict[str, Any]:
    """The bar's count (seeds landing >= BAR_SHARE) after each of the last half of the episodes: how much of
    a pass or fail after episode BAR_EPISODE is that episode's luck. Shown beside the bar, not judged."""
    first = episodes // 2 + 1
    counts = [sum(r["episodes"][k - 1]["landed"] >= BAR_SHARE for r in runs) for k in range(first, episodes + 1)]
    meeting = sum(c >= BAR_SEEDS * len(runs) / BAR_OF for c in counts)
    return {"episodes": [first, episodes], "counts": counts, "min": min(counts), "median": float(np.median(counts)),
            "max": max(counts), "episodes_meeting": meeting,
            "line": (f"the same count after each of episodes {first}-{episodes} (not a bar): min {min(counts)}, "
                     f"median {np.median(counts):g}, max {max(counts)}; {BAR_SEEDS}/{BAR_OF} or more after "
                     f"{meeting} of {len(counts)} episodes")}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--rollouts", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--speed-steps", type=int, default=3000)
    parser.add_argument("--skip-speed", action="store_true")
    parser.add_argument("--skip-learning", action="store_true")
    parser.add_argument("--protocol", type=Path, default=PROTOCOL, help="whose simulated teacher to use")
    parser.add_argument("--task", action="append", default=[], metavar="FIELD=VALUE",
                        help="a fishing task field for this run, e.g. immediate_updates=0 (repeatable)")
    parser.add_argument("--teacher", action="append", default=[], metavar="FIELD=VALUE",
                        help="a teacher parameter over the protocol's, e.g. reaction_delay=0 (repeatable)")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("fishing.json"))
    args = parser.parse_args()
    if args.episodes < 1 or args.seeds < 1 or args.rollouts < 1:
        parser.error("--episodes, --seeds and --rollouts must be at least 1")
    teacher = {**load_protocol(args.protocol).simulated.teacher, **settings(args.teacher, parser, "--teacher")}
    overrides = settings(args.task, parser, "--task")
    try:  # refused before anything runs, with the field's name, rather than in every worker
        get_task("fishing", **overrides)
        TeacherParams.from_dict(teacher)
    except ValueError as exc:
        parser.error(str(exc))
    payload: dict[str, Any] = {"args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()}}
    status = 0
    if not args.skip_speed:
        common.single_thread()
        s = speed(args.speed_steps)
        payload["speed"] = s
        frame = (f"{s['frame_ms_mean']:.1f} / {s['frame_ms_p99']:.1f}" if "frame_ms_mean" in s
                 else f"n/a ({s['frame_error']})")
        print(common.table(["steps/s", "ms per step", "reset ms (with start motion)", "frame ms mean / p99"],
                           [[f"{s['steps_per_s']:.0f}", f"{s['step_ms']:.2f}", f"{s['reset_ms']:.1f}", frame]]))
    if not args.skip_learning:
        refs = references(args.rollouts)
        payload["references"] = refs
        print(common.table(["reference policy (no learning)", "landed", "rested at some step", "return"],
                           [[r["policy"], f"{r['landed']:.0%}", f"{r['rested']:.0%}", f"{r['return']:.1f}"]
                            for r in refs]))
        print()
        jobs = [(seed, args.episodes, args.rollouts, teacher, overrides) for seed in range(args.seeds)]
        t0 = time.perf_counter()
        runs = []
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            for r in pool.map(teach_run, jobs):
                runs.append(r)
                h = r["episodes"]
                print(f"  seed {r['seed']}: taught {r['taught']} episodes, landed {h[-1]['landed']:.0%} after episode "
                      f"{len(h)}, {r['seconds']:.0f} s", flush=True)
        headers, rows, curve_headers, curve_rows = learning_tables(runs, args.episodes)
        verdict, the_bar = bar(runs, args.episodes)
        print()
        print(common.table(headers, rows))
        print()
        print(common.table(curve_headers, curve_rows))
        print("* carried forward: the teacher had stopped; the run's last evaluation is repeated")
        print(f"total {time.perf_counter() - t0:.0f} s with {args.workers} workers")
        around = bar_by_episode(runs, args.episodes)
        if verdict == "PARTIAL":
            print(the_bar.text)
            status = 2
        else:
            status = common.exit_code([the_bar])
        print(around["line"])
        payload |= {"teacher": teacher, "task_overrides": overrides,
                    "eval_seeds": [EVAL_SEED_BASE + k for k in range(args.rollouts)],
                    "bar": {"verdict": verdict, "line": str(the_bar), "partial": verdict == "PARTIAL"},
                    "bar_by_episode": around,
                    "tables": {"seeds": {"headers": headers, "rows": rows},
                               "curve": {"headers": curve_headers, "rows": curve_rows}},
                    "runs": runs}
    common.write_json(args.out, payload)
    return status


if __name__ == "__main__":
    sys.exit(main())
