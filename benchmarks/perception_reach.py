"""Whether the perception model can teleoperate like the people, and how far a fitted profile is from that.

A perception study of the fit (`analysis.calibration.fit`, ``TASK/perception/SPACE``) searches the
perception and motor parameters (`analysis.calibration.space.PERCEPTION`) for teleoperation whose
return and keys (agreement with the perceived rule) are like the people's. Here the same ranges are
sampled at random instead (``--profiles`` profiles, one seeded generator, no spread between simulated
people), each simulated as the fit's perception study simulates a trial (``--people`` simulated people,
the fit's teleoperation episodes each, or with ``--search-episodes people`` the people's), and the best
``--best`` by that loss are judged again on ``--judge`` simulated people no search used (ids from 1000),
each teleoperating as many episodes as the people did (drawn from their range, as a profile draws it):
the judged loss says what the model can reach, free of the search's luck. The profile of ``--profile``
(default: the shipped calibrated one; its teacher and spread for that task and space) is judged on the
same people, beside them.

The loss is the fit's: the sum over the study's targets of ``z_mean**2 + z_sd**2`` (lower is better).

    python -m benchmarks.perception_reach --study lunarlander/perception/action [--profiles 150] [--people 6]
                                          [--best 6] [--judge 12] [--seed 0] [--data-dir DIR]

Prints a table, writes JSON next to this file (``perception_reach-TASK-SPACE.json``, or ``--out``). No
bar: a diagnosis of the model and of the fit's search.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import common
from benchmarks.fit_noise import JUDGE_FIRST, make_job

ROOT = Path(__file__).resolve().parents[1]


def random_values(params: Any, rng: np.random.Generator) -> dict[str, float | int]:
    """One draw of every parameter in ``params`` (`analysis.calibration.space.Param`), uniform on its
    range (on the log scale where the fit searches it so)."""
    values: dict[str, float | int] = {}
    for p in params:
        if p.kind == "int":
            values[p.name] = int(rng.integers(int(p.low), int(p.high) + 1))
        elif p.log:
            values[p.name] = float(np.exp(rng.uniform(np.log(p.low), np.log(p.high))))
        else:
            values[p.name] = float(rng.uniform(p.low, p.high))
    return values


def profile_teacher(path: Path, task: str, space_name: str) -> dict[str, Any]:
    """``{"teacher": ..., "variation": ...}`` of ``task`` and ``space_name`` in a calibrated profile file
    (`study.teacher_profile.load_profile`: validated; ValueError naming the file otherwise)."""
    from study.protocol_errors import ProtocolError
    from study.teacher_profile import load_profile

    try:
        data = load_profile(path)
    except ProtocolError as exc:
        raise ValueError(f"--profile {exc}") from None
    try:
        part = data["tasks"][task][space_name]
    except (KeyError, TypeError):
        raise ValueError(f"--profile {path}: no teacher for task {task!r} in the {space_name} space") from None
    return {"teacher": dict(part["teacher"]), "variation": dict(part.get("variation") or {})}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--study", default="lunarlander/perception/action")
    parser.add_argument("--profiles", type=int, default=150, help="random profiles searched")
    parser.add_argument("--people", type=int, default=6, help="simulated people per searched profile")
    parser.add_argument("--best", type=int, default=6, help="the best searched profiles judged again")
    parser.add_argument("--judge", type=int, default=12, help="fresh simulated people each judged profile meets")
    parser.add_argument("--search-episodes", choices=("fit", "people"), default="fit",
                        help="teleoperation episodes per searched person: the fit's perception studies' (3), or "
                             "as many as the people did (state-space teleoperation improves over its episodes)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", type=Path, default=ROOT / "protocols" / "calibrated-2020.yaml")
    parser.add_argument("--data-dir", type=Path, default=None,
                        help="an imported store (default: the 2020 data imported into a temporary folder)")
    parser.add_argument("--legacy", type=Path, default=common.legacy_2020())
    parser.add_argument("--out", type=Path, default=None,
                        help="the JSON written (default: benchmarks/perception_reach-TASK-SPACE.json)")
    args = parser.parse_args(argv)
    out = args.out or ROOT / "benchmarks" / f"perception_reach-{args.study.replace('/perception/', '-')}.json"
    sizes = {"--profiles": args.profiles, "--people": args.people, "--best": args.best, "--judge": args.judge}
    small = [f"{k} {v}" for k, v in sizes.items() if v < 1]
    if small:
        print(f"error: {', '.join(small)}: each must be at least 1", file=sys.stderr)
        return 2
    common.single_thread()

    from analysis.calibration import fit, simulate, space, targets
    from tips.tasks import get_task

    with tempfile.TemporaryDirectory() as tmp:
        data_dir = common.people_store(args.data_dir, args.legacy, Path(tmp))
        try:
            episodes = {"perception_teleop_episodes": None} if args.search_episodes == "people" else {}
            search_job = make_job(args.study, data_dir, replace(fit.Settings(), seed=args.seed, people=args.people,
                                                                **episodes))
            if search_job.stage != "perception":
                raise ValueError(f"--study {args.study!r}: expected TASK/perception/(state|action)")
            fitted = profile_teacher(args.profile, search_job.task, search_job.unit)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        # judged as the fitted profile is used: every simulated person teleoperates the people's episodes
        judge_job = replace(search_job, settings=replace(search_job.settings, perception_teleop_episodes=None))
        judged_people = range(JUDGE_FIRST, JUDGE_FIRST + args.judge)
        rng = np.random.default_rng(args.seed)
        sim = simulate.TaskSimulator(get_task(search_job.task, **search_job.overrides), args.seed)
        started = time.perf_counter()
        searched, rows = [], []
        try:
            for _ in range(args.profiles):
                values = random_values(space.PERCEPTION, rng)
                profile = {"teacher": {"action_model": "perceived", **values}, "variation": {}}
                loss, parts = fit.judge(search_job, profile, fit.fit_people(search_job), sim)
                searched.append({"values": values, "search_loss": loss, "search_parts": parts})
            search_seconds = time.perf_counter() - started
            best = sorted(searched, key=lambda r: r["search_loss"])[:args.best]
            for rank, r in enumerate(best, 1):
                profile = {"teacher": {"action_model": "perceived", **r["values"]}, "variation": {}}
                rows.append({"rank": rank, **r, **_judged(fit, targets, judge_job, sim, profile, judged_people)})
            shipped = {"profile": str(args.profile), "teacher": fitted["teacher"], "variation": fitted["variation"],
                       **_judged(fit, targets, judge_job, sim, fitted, judged_people)}
        finally:
            sim.close()

    names = sorted(search_job.people)
    searched_episodes = ("the people's" if args.search_episodes == "people"
                         else str(search_job.settings.perception_teleop_episodes))
    print(f"\n## {args.study}: {args.profiles} random profiles on {args.people} simulated people each, "
          f"{searched_episodes} teleoperation episodes each ({search_seconds:.0f} s); the best {args.best} and the "
          f"fitted profile judged on {args.judge} fresh ones, the people's episodes each\n")
    print("people: " + "; ".join(f"{t} {m:.3f} ± {sd:.3f}" for t, (m, sd) in sorted(search_job.people.items())))
    print()
    params = [p.name for p in space.PERCEPTION]

    def cells(r: dict[str, Any]) -> list[str]:
        return [f"{r['judged'][t]['mean']:.3f} ± {r['judged'][t]['sd']:.3f} ({r['judged_parts'][t]:.2f})"
                for t in names]

    print(common.table(
        ["profile", "search loss", "judged loss", *[f"judged {t.split('/')[0]} (loss)" for t in names], *params],
        [(f"random #{r['rank']}", f"{r['search_loss']:.2f}", f"{r['judged_loss']:.2f}", *cells(r),
          *[_short(r["values"][n]) for n in params]) for r in rows]
        + [(f"fitted ({args.profile.name})", "-", f"{shipped['judged_loss']:.2f}", *cells(shipped),
            *[_short(fitted["teacher"].get(n, "-")) for n in params])]))
    common.write_json(out, {"study": args.study, "profiles": args.profiles, "people": args.people,
                            "search_episodes": args.search_episodes,
                            "judge": args.judge, "seed": args.seed, "people_targets": search_job.people,
                            "search_seconds": round(search_seconds, 1), "best": rows, "fitted": shipped,
                            "searched_losses": [r["search_loss"] for r in searched],
                            "time": time.strftime("%Y-%m-%d %H:%M")})
    return 0


def _judged(fit: Any, targets: Any, job: Any, sim: Any, profile: dict[str, Any], people: range) -> dict[str, Any]:
    """``profile`` on ``people`` as ``job`` simulates them: the loss, its parts, and the simulated mean and sd
    per target."""
    values = fit.simulate_people(job, sim, profile, people)
    loss, parts = fit.loss_of(job.people, values, job.scales)
    summary = targets.summarise(values).set_index("target")
    return {"judged_loss": loss, "judged_parts": parts,
            "judged": {t: {"mean": float(summary.loc[t, "mean"]), "sd": float(summary.loc[t, "sd"]),
                           "n": int(summary.loc[t, "n"])} for t in job.people if t in summary.index}}


def _short(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


if __name__ == "__main__":
    raise SystemExit(main())
