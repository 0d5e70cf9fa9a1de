"""Do the teleoperation key targets measure a person? Simulated people of a known trait, measured.

The fit reads a person's reaction from their teleoperation keys: the lag (0 to
`analysis.calibration.agreement.MAX_LAG` steps) at which their executed actions agree best with the
perceived rule, and that agreement (`analysis.calibration.agreement`). This script runs simulated
people whose ``--field`` (``reaction_delay``, default, ``error_probability``, ``press_steps`` or
``decision_interval``) is set, everything
else the profile's teacher for that task and space, through the same teleoperation the fit simulates
(`analysis.calibration.simulate.TaskSimulator`), and measures their lag and agreement with the same
function that reads the people's steps. Where a target follows the set trait, it tells people apart
by it; where it does not, the target constrains something else (in state space the keys reach the
environment through the inverse dynamics model, which chooses the action).

    python -m benchmarks.lag_recovery [--profile protocols/calibrated-2020.yaml] [--field reaction_delay]
                                      [--values 0,2,4,6,8] [--people 4] [--episodes 3]
                                      [--tasks cartpole,reacher,lunarlander]

Per task, space and value: the measured lag (median, range over the people) and agreement (mean). Per
task and space: the slopes of measured lag and agreement on the set value (least squares over every
person). No bar: this measures the measuring instrument, not the code's speed or learning. Writes
benchmarks/lag_recovery.json (``--field reaction_delay``) or lag_recovery-FIELD.json.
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
FIELDS = {"reaction_delay": "0,2,4,6,8", "error_probability": "0,0.1,0.2,0.3,0.4", "press_steps": "1,3,5,7,9",
          "decision_interval": "1,3,5,7,9"}  # field: default values


def measure(teacher: dict, task_name: str, space: str, field: str, values: list[float], people: int,
            episodes: int, seed: int) -> pd.DataFrame:
    """One row per (value of ``field``, person): the lag and agreement measured on their teleoperation steps."""
    from analysis.calibration import agreement
    from analysis.calibration.simulate import TaskSimulator
    from tips.tasks import get_task
    from tips.teachers import TeacherParams

    task = get_task(task_name)
    sim = TaskSimulator(task, seed)
    rows = []
    try:
        for value in values:
            params = TeacherParams.from_dict({**teacher, field: value})
            for person in range(1, people + 1):
                steps: list[pd.DataFrame] = []
                sim.run(CONDITIONS[space], params, person, episodes, stop=False, steps=steps)
                sets = agreement.per_set(pd.concat(steps, ignore_index=True), {task_name: task})
                for _, r in sets.iterrows():
                    rows.append({"task": task_name, "space": space, "value": value, "person": person,
                                 "lag": int(r["lag"]), "agreement": float(r["value"]), "pairs": int(r["pairs"])})
    finally:
        sim.close()
    return pd.DataFrame(rows)


def slope(g: pd.DataFrame, measured: str) -> float:
    """Least-squares slope of the ``measured`` column on the set value (lag on delay: 1 follows step for step)."""
    x, y = g["value"].to_numpy(dtype=float), g[measured].to_numpy(dtype=float)
    return float(np.polyfit(x, y, 1)[0]) if np.ptp(x) > 0 else float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", type=Path, default=ROOT / "protocols" / "calibrated-2020.yaml")
    ap.add_argument("--field", choices=tuple(FIELDS), default="reaction_delay")
    ap.add_argument("--values", default=None, help="comma-separated values of --field (default: " +
                    "; ".join(f"{k} {v}" for k, v in FIELDS.items()) + ")")
    ap.add_argument("--people", type=int, default=4)
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--tasks", default="cartpole,reacher,lunarlander")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    from study.teacher_profile import TEACHER_VARIATION_FIELDS
    from tips.teachers import TeacherParams

    kind = int if TEACHER_VARIATION_FIELDS[args.field] == "int" else float
    out = args.out or HERE / ("lag_recovery.json" if args.field == "reaction_delay"
                              else f"lag_recovery-{args.field}.json")
    tasks = [t for t in args.tasks.split(",") if t]
    try:
        values = [kind(v) for v in (args.values or FIELDS[args.field]).split(",")]
        for value in values:  # a value the teacher does not allow is refused before anything runs
            TeacherParams.from_dict({args.field: value})
    except ValueError as exc:
        print(f"--values {args.values}: not {kind.__name__} values {args.field} allows ({exc})", file=sys.stderr)
        return 2
    try:
        teachers = {(t, s): profile_teacher(args.profile, t, s)["teacher"] for t in tasks for s in CONDITIONS}
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    single_thread()
    started = time.perf_counter()
    frames = [measure(teacher, t, s, args.field, values, args.people, args.episodes, args.seed)
              for (t, s), teacher in teachers.items()]
    rows = pd.concat(frames, ignore_index=True)
    seconds = time.perf_counter() - started

    by_value = []
    for (task, space, value), g in rows.groupby(["task", "space", "value"], sort=False):
        by_value.append([task, space, value, f"{int(g['lag'].median())} ({g['lag'].min()}-{g['lag'].max()})",
                         f"{g['agreement'].mean():.2f}", len(g)])
    print(f"Measured teleoperation lag and agreement against the set {args.field}; profile {args.profile.name}, "
          f"{args.people} simulated people x {args.episodes} episodes per value, seed {args.seed} ({seconds:.0f} s)\n")
    print(table(["task", "space", f"set {args.field}", "measured lag (steps): median (range)", "agreement (mean)",
                 "people"], by_value))
    slopes = {(task, space): (slope(g, "lag"), slope(g, "agreement"))
              for (task, space), g in rows.groupby(["task", "space"], sort=False)}
    print()
    print(table(["task", "space", f"slope of measured lag on {args.field}", f"slope of agreement on {args.field}"],
                [[t, s, f"{lag:+.2f}", f"{agree:+.3f}"] for (t, s), (lag, agree) in slopes.items()]))
    write_json(out, {"profile": str(args.profile), "field": args.field, "values": values, "people": args.people,
                     "episodes": args.episodes, "seed": args.seed, "seconds": seconds,
                     "rows": rows.to_dict("records"),
                     "slopes": {f"{t}/{s}": lag for (t, s), (lag, _) in slopes.items()},
                     "agreement_slopes": {f"{t}/{s}": agree for (t, s), (_, agree) in slopes.items()}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
