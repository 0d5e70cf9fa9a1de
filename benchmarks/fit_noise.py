"""How much a calibration study's result owes to the search's luck: one study at several sizes, judged afresh.

A study of the fit (`analysis.calibration.fit`) picks its best trial on a few simulated people and
checks its best few on a few others. Both are noisy, so the chosen profile is judged here once more,
on ``--judge`` simulated people no trial or check used (ids from 1000); the judged loss (sum over the
study's targets of ``z_mean**2 + z_sd**2``, as in the fit; lower is better) is what the study's size
buys. Each size is ``TRIALSxPEOPLE`` (Optuna trials x simulated people per trial); the selection's people
are the fit's (``select_people``, or as many as a trial's where it has more). Sizes cost in proportion
to trials x people; each runs with every seed of ``--seeds``, so that a size's spread over seeds shows
how much of one fit's result is luck. A teaching study starts from the stage's default start, so its
losses are comparable between sizes, not with a whole fit's; with ``--start-from`` a fit's storage, it
starts where that fit's perception study of its space ended, as in that fit. ``--held-trials`` sets
`Settings.perception_held_trials` (a teaching study's first trials search its teaching parameters alone);
``--correction-band`` sets `Settings.correction_band` (a teaching study also searches the band a person
corrects by).

    python -m benchmarks.fit_noise --study cartpole/perception/action --sizes 48x4,48x16 --seeds 0,1,2,3

Prints a table per run and per size, writes JSON next to this file (or ``--out``). No bar: a
measurement for choosing the fit's defaults.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from benchmarks import common

ROOT = Path(__file__).resolve().parents[1]
JUDGE_FIRST = 1000  # judged people's ids: far above any fit's or selection's


def parse_sizes(text: str) -> list[tuple[int, int]]:
    """``48x4,48x16`` as [(48, 4), (48, 16)]; ValueError naming what is wrong."""
    sizes = []
    for part in text.split(","):
        trials, sep, people = part.strip().partition("x")
        if not sep or not trials.isdigit() or not people.isdigit() or int(trials) < 1 or int(people) < 1:
            raise ValueError(f"--sizes: {part!r} is not TRIALSxPEOPLE with both at least 1 (e.g. 48x4)")
        sizes.append((int(trials), int(people)))
    return sizes


def make_job(study: str, data_dir: Path, settings: Any) -> Any:
    """The fit's job for ``study`` (``task/perception/<space>`` or ``task/teaching/<method>``) on the
    people of the imported store ``data_dir``, built as `analysis.calibration.fit.calibrate` builds it
    (no storage yet)."""
    from analysis.calibration import fit, space
    from analysis.calibration.run import people_frames
    from tips.tasks import get_task

    task, stage, unit = (study.split("/") + ["", "", ""])[:3]
    units = fit.SPACE_OF_TELEOP if stage == "perception" else fit.METHOD_SPACE
    if stage not in ("perception", "teaching") or unit not in units:
        raise ValueError(f"--study {study!r}: expected TASK/perception/(state|action) or "
                         "TASK/teaching/(tips|dcoach)")
    data, episodes, _tlx, tasks = people_frames(data_dir)  # every task: a mean's scale pools them (`mean_scales`)
    if task not in tasks:
        raise ValueError(f"--study {study!r}: {data_dir} has no sets of task {task!r}; it has: {', '.join(tasks)}")
    every = {g.task: dict(g.overrides) for g in data.protocol.tasks if g.task in tasks}
    overrides = every.get(task, {})
    values = fit.people_values(episodes, data.steps, {t: get_task(t, **every.get(t, {})) for t in tasks})
    cap = data.protocol.episodes.max_per_condition
    sp = unit if stage == "perception" else fit.METHOD_SPACE[unit]
    counts = fit.teleop_counts(episodes, task, fit.SPACE_OF_TELEOP[sp], cap)
    if stage == "perception":
        return fit.perception_job("", task, unit, values, overrides, counts, settings, cap)
    fixed = space.stop_rule_fixed(fit.episode_counts(values, task, unit), cap)
    return fit.teaching_job("", task, unit, values, overrides, counts, fixed, {}, settings, cap)


def perception_choice(storage: Path, teaching: Any, data_dir: Path, tmp: Path) -> dict[str, Any]:
    """The values the perception study of ``teaching``'s space chose in the fit whose Optuna storage is
    ``storage`` (a copy of it is read; ValueError where it has no such finished study)."""
    import shutil

    import optuna

    from analysis.calibration import fit

    if teaching.stage != "teaching":
        raise ValueError("--start-from: only a teaching study starts from a perception study's choice")
    if not storage.is_file():
        raise ValueError(f"--start-from: {storage} is not a file (a fit's .optuna.db)")
    copy = tmp / "start-from.optuna.db"
    shutil.copyfile(storage, copy)
    name = f"{teaching.task}/perception/{fit.METHOD_SPACE[teaching.unit]}"
    url = f"sqlite:///{copy}"
    try:
        trials = [t for t in optuna.load_study(study_name=name, storage=url).trials
                  if t.state == optuna.trial.TrialState.COMPLETE]
    except KeyError:
        raise ValueError(f"--start-from: {storage} holds no study {name!r}") from None
    job = replace(make_job(name, data_dir, fit.Settings()), storage=url, trials=len(trials))
    return fit.run_study(job).params  # finished: no trial runs, the stored judgements choose


def parse_held(text: str) -> int | None:
    """``--held-trials``: a count of 0 or more, or 'all' (None)."""
    if text.strip() == "all":
        return None
    try:
        held = int(text)
    except ValueError:
        held = -1
    if held < 0:
        raise ValueError(f"--held-trials {text}: expected 0 (none held) or more, or 'all'")
    return held


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--study", default="cartpole/perception/action")
    parser.add_argument("--sizes", default="48x4,48x16")
    parser.add_argument("--seeds", default="0,1,2,3")
    parser.add_argument("--judge", type=int, default=24, help="fresh simulated people each chosen profile is judged on")
    parser.add_argument("--data-dir", type=Path, default=None,
                        help="an imported store (default: the 2020 data imported into a temporary folder)")
    parser.add_argument("--legacy", type=Path, default=common.legacy_2020())
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "fit_noise.json")
    parser.add_argument("--held-trials", default="0",
                        help="a teaching study's first trials with its perception held at its start, or 'all' "
                             "(`Settings.perception_held_trials`)")
    parser.add_argument("--start-from", type=Path, default=None,
                        help="a fit's Optuna storage: a teaching study starts where that fit's perception study of "
                             "its space ended, as in that fit (the file is read, not changed)")
    parser.add_argument("--correction-band", action="store_true",
                        help="a teaching study also searches correction_band_scale (`Settings.correction_band`)")
    args = parser.parse_args(argv)
    try:
        sizes = parse_sizes(args.sizes)
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    common.single_thread()

    from analysis.calibration import fit
    from study.errors import UsageError

    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        data_dir = common.people_store(args.data_dir, args.legacy, Path(tmp))
        try:
            held = parse_held(args.held_trials)
            prototype = make_job(args.study, data_dir, fit.Settings(perception_held_trials=held,
                                                                         correction_band=args.correction_band))
            if args.start_from is not None:
                prototype = replace(prototype, start=perception_choice(args.start_from, prototype, data_dir, Path(tmp)))
        except (ValueError, UsageError) as exc:  # UsageError: a storage fitted with other settings
            print(f"error: {exc}", file=sys.stderr)
            return 2
        for seed in seeds:
            for trials, people in sizes:
                per_trial = {"people": people} if prototype.stage == "perception" else {"people_teaching": people}
                job = replace(prototype, storage=f"sqlite:///{tmp}/{seed}-{trials}x{people}.optuna.db",
                              settings=replace(prototype.settings, budget=trials, seed=seed, **per_trial))
                started = time.perf_counter()
                result = fit.run_study(job)
                seconds = time.perf_counter() - started
                judged, parts = fit.judge(job, result.profile, range(JUDGE_FIRST, JUDGE_FIRST + args.judge))
                runs.append({"seed": seed, "trials": trials, "people": people, "seconds": round(seconds, 1),
                             "trial_loss": result.trial_loss, "selection_loss": result.loss, "judged_loss": judged,
                             "judged_parts": parts, "chosen_trial": result.selected, "params": result.params})
                print(f"seed {seed} {trials}x{people}: judged {judged:.3f} ({seconds:.0f} s)", flush=True)

    print(f"\n## {args.study}: chosen profiles judged on {args.judge} fresh simulated people\n")
    print(common.table(["seed", "trials x people", "seconds", "trial loss", "selection loss", "judged loss"],
                       [(r["seed"], f"{r['trials']}x{r['people']}", r["seconds"], f"{r['trial_loss']:.3f}",
                         f"{r['selection_loss']:.3f}", f"{r['judged_loss']:.3f}") for r in runs]))
    summary = []
    for trials, people in sizes:
        judged = [r["judged_loss"] for r in runs if (r["trials"], r["people"]) == (trials, people)]
        seconds = [r["seconds"] for r in runs if (r["trials"], r["people"]) == (trials, people)]
        summary.append({"trials": trials, "people": people, "runs": len(judged),
                        "median_judged_loss": statistics.median(judged), "worst_judged_loss": max(judged),
                        "mean_seconds": statistics.fmean(seconds)})
    print(f"\n## Per size ({len(seeds)} seeds)\n")
    print(common.table(["trials x people", "runs", "median judged loss", "worst judged loss", "mean seconds"],
                       [(f"{s['trials']}x{s['people']}", s["runs"], f"{s['median_judged_loss']:.3f}",
                         f"{s['worst_judged_loss']:.3f}", f"{s['mean_seconds']:.0f}") for s in summary]))
    common.write_json(args.out, {"study": args.study, "judge": args.judge, "held_trials": held,
                                 "correction_band": args.correction_band,
                                 "start_from": str(args.start_from) if args.start_from else None,
                                 "start": prototype.start,
                                 "seeds": seeds, "runs": runs, "sizes": summary,
                                 "time": time.strftime("%Y-%m-%d %H:%M")})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
