"""Does the teleoperation lag target measure a reaction delay? Simulated people of known delay, measured.

The fit reads a person's reaction from their teleoperation keys: the lag (0 to
`analysis.calibration.agreement.MAX_LAG` steps) at which their executed actions agree best with the
perceived rule (`analysis.calibration.agreement`). This script runs simulated people whose
``reaction_delay`` is set, everything else the profile's teacher for that task and space, through
the same teleoperation the fit simulates (`analysis.calibration.simulate.TaskSimulator`) and measures
their lag and agreement with the same function that reads the people's steps. Where the measured lag
follows the set delay, the target tells reactions apart; where it does not, a lag target in that
space constrains something else (in state space the keys reach the environment through the inverse
dynamics model, which chooses the action).

    python -m benchmarks.lag_recovery [--profile protocols/calibrated-2020.yaml] [--delays 0,2,4,6,8]
                                      [--people 4] [--episodes 3] [--tasks cartpole,reacher,lunarlander]

Per task, space and delay: the measured lag (median, range over the people) and agreement (mean).
Per task and space: the slope of measured lag on set delay (least squares over every person). No bar:
this measures the measuring instrument, not the code's speed or learning.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.common import single_thread, table, write_json
from benchmarks.perception_reach import profile_teacher

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CONDITIONS = {"state": "teleop_state", "action": "teleop_action"}


def measure(teacher: dict, task_name: str, space: str, delays: list[int], people: int, episodes: int,
            seed: int) -> pd.DataFrame:
    """One row per (delay, person): the lag and agreement measured on their teleoperation steps."""
    from analysis.calibration import agreement
    from analysis.calibration.simulate import TaskSimulator
    from tips.tasks import get_task
    from tips.teachers import TeacherParams

    task = get_task(task_name)
    sim = TaskSimulator(task, seed)
    rows = []
    try:
        for delay in delays:
            params = TeacherParams.from_dict({**teacher, "reaction_delay": delay})
            for person in range(1, people + 1):
                steps: list[pd.DataFrame] = []
                sim.run(CONDITIONS[space], params, person, episodes, stop=False, steps=steps)
                sets = agreement.per_set(pd.concat(steps, ignore_index=True), {task_name: task})
                for _, r in sets.iterrows():
                    rows.append({"task": task_name, "space": space, "delay": delay, "person": person,
                                 "lag": int(r["lag"]), "agreement": float(r["value"]), "pairs": int(r["pairs"])})
    finally:
        sim.close()
    return pd.DataFrame(rows)


def slope(g: pd.DataFrame) -> float:
    """Least-squares slope of measured lag on set delay (1: the lag follows the delay step for step)."""
    x, y = g["delay"].to_numpy(dtype=float), g["lag"].to_numpy(dtype=float)
    return float(np.polyfit(x, y, 1)[0]) if np.ptp(x) > 0 else float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", type=Path, default=ROOT / "protocols" / "calibrated-2020.yaml")
    ap.add_argument("--delays", default="0,2,4,6,8")
    ap.add_argument("--people", type=int, default=4)
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--tasks", default="cartpole,reacher,lunarlander")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=HERE / "lag_recovery.json")
    args = ap.parse_args(argv)
    delays = [int(d) for d in args.delays.split(",")]
    tasks = [t for t in args.tasks.split(",") if t]
    try:
        teachers = {(t, s): profile_teacher(args.profile, t, s)["teacher"] for t in tasks for s in CONDITIONS}
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    single_thread()
    started = time.perf_counter()
    frames = [measure(teacher, t, s, delays, args.people, args.episodes, args.seed)
              for (t, s), teacher in teachers.items()]
    rows = pd.concat(frames, ignore_index=True)
    seconds = time.perf_counter() - started

    by_delay = []
    for (task, space, delay), g in rows.groupby(["task", "space", "delay"], sort=False):
        by_delay.append([task, space, delay, f"{int(g['lag'].median())} ({g['lag'].min()}-{g['lag'].max()})",
                         f"{g['agreement'].mean():.2f}", len(g)])
    print(f"Measured teleoperation lag against the set reaction delay; profile {args.profile.name}, "
          f"{args.people} simulated people x {args.episodes} episodes per delay, seed {args.seed} ({seconds:.0f} s)\n")
    print(table(["task", "space", "set delay (steps)", "measured lag: median (range)", "agreement (mean)", "people"],
                by_delay))
    slopes = [[task, space, f"{slope(g):+.2f}"] for (task, space), g in rows.groupby(["task", "space"], sort=False)]
    print()
    print(table(["task", "space", "slope of measured lag on set delay"], slopes))
    write_json(args.out, {"profile": str(args.profile), "delays": delays, "people": args.people,
                          "episodes": args.episodes, "seed": args.seed, "seconds": seconds,
                          "rows": rows.to_dict("records"),
                          "slopes": {f"{t}/{s}": float(v) for t, s, v in slopes}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
