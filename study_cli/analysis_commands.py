"""The commands that read a study: analyze (the HTML report) and figures (the paper figures only).

Progress goes to stderr; the last line on stdout is the report's path (analyze) or the figure files
(figures). The analysis packages (matplotlib, scipy, statsmodels) are imported only when one of
these commands runs, so that every other command starts about a second sooner.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from study.errors import UsageError
from study.executors import make_executor
from study.location import locate_study
from study_cli.output import console
from study_cli.study_commands import add_executor_options, add_study_options, positive


def progress(message: str) -> None:
    console.print(message, markup=False)


def outside_the_data(out: str | None, data_dir: Path) -> None:
    """UsageError where ``--out`` is the study's data directory or inside it: a report and its cache are
    never written among the participants' data."""
    if out is None:
        return
    target, data = Path(out).resolve(), Path(data_dir).resolve()
    if target == data or data in target.parents:
        raise UsageError(f"--out {out}: inside the study's data directory {data_dir}; reports and their caches "
                         "are written outside the participants' data: give a folder outside it")


def cmd_analyze(args: argparse.Namespace) -> int:
    """Write the HTML report (figures, tables, statistics) and print its path."""
    from analysis.report import build_report

    protocol, data_dir = locate_study(args.protocol, args.data_dir)
    outside_the_data(args.out, data_dir)
    executor = None
    if not args.skip_baselines and (args.executor != "process" or args.address is not None):
        executor = make_executor(args.executor, args.workers, args.address, packages=("tips", "study", "analysis"))
    try:
        report = build_report(data_dir, protocol, args.out, skip_baselines=args.skip_baselines,
                              workers=args.workers, progress=progress, executor=executor, people_dir=args.people)
    finally:
        if executor is not None:
            executor.close()
    for warning in report.notes:
        progress(f"note: {warning}")
    progress("done (" + ", ".join(f"{k} {v:.1f} s" for k, v in report.timings.items()) + ")")
    print(report.path)
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    """Write the paper figures only (BC* / GAIL* from an earlier `study analyze` of the same place, if any)."""
    from analysis.figures import FORMATS, parse_formats
    from analysis.report import write_paper_figures

    formats = parse_formats(args.format)
    if formats is None:
        raise UsageError(f"--format {args.format!r}: expected a comma-separated list of {', '.join(FORMATS)}")
    protocol, data_dir = locate_study(args.protocol, args.data_dir)
    outside_the_data(args.out, data_dir)
    files, notes = write_paper_figures(data_dir, protocol, args.out, formats, progress=progress)
    for note in notes:
        progress(f"note: {note}")
    for path in files:
        print(path)
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit simulated participants to an imported store of people; print the profile's path."""
    from analysis.calibration.fit import Settings
    from analysis.calibration.run import calibrate_store

    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()] if args.tasks else None
    given = {"budget": args.budget, "people": args.people, "people_teaching": args.people_teaching}
    settings = Settings(seed=args.seed, workers=args.workers, **{k: v for k, v in given.items() if v is not None})
    run = calibrate_store(args.data, args.out, settings, tasks, progress=progress)
    check = run.calibration.check
    cheap = [r.name for r in run.calibration.studies if r.trials > settings.budget]
    more = f" ({settings.cheap_factor} times as many in cheap ones: {', '.join(cheap)})" if cheap else ""
    progress(f"fitted in {run.calibration.seconds:.0f} s ({settings.budget} trials per study{more} on "
             f"{settings.people} (perception) and {settings.people_teaching} (teaching) simulated people each, "
             f"seed {args.seed}); "
             f"check simulation: {int(check['passes'].sum())} of {len(check)} targets within the bar")
    progress(f"fit record: {run.fit_json}; Optuna storage (resumable): {run.storage}")
    print(run.out)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add this group's sub-commands to the ``study`` parser."""
    p = sub.add_parser("analyze", help="the HTML report: performance, learning curves, baselines, TLX, statistics")
    add_study_options(p)
    p.add_argument("--out", help="report directory (default: reports/<study name>)")
    p.add_argument("--skip-baselines", action="store_true", help="leave out BC* and GAIL*")
    p.add_argument("--people", help="an imported store of people: add the calibration section (simulated vs them)")
    add_executor_options(p)  # where BC* and GAIL* train
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("figures", help="the paper figures only, in a style fit for a two-column paper")
    add_study_options(p)
    p.add_argument("--out", help="report directory (default: reports/<study name>)")
    p.add_argument("--format", default="pdf,png,svg", help="comma-separated: pdf, png, svg")
    p.set_defaults(func=cmd_figures)

    p = sub.add_parser("calibrate", help="fit simulated participants to an imported store of people")
    p.add_argument("--data", required=True, help="an imported study store (`study import tips2020 ... --data-dir`)")
    p.add_argument("--out", required=True, help="the profile file to write, e.g. protocols/calibrated-2020.yaml")
    p.add_argument("--budget", type=positive, default=None,
                   help="Optuna trials per study, 4 studies per task (default: analysis.calibration.fit.Settings)")
    p.add_argument("--people", type=positive, default=None,
                   help="simulated people per trial of a perception study and in the check simulation (default: "
                        "analysis.calibration.fit.Settings): more give a less noisy fit for proportionally more "
                        "time (benchmarks/fit_noise.py)")
    p.add_argument("--people-teaching", type=positive, default=None,
                   help="simulated people per trial of a teaching study, the studies that are most of a fit's time "
                        "(default: analysis.calibration.fit.Settings)")
    p.add_argument("--workers", type=positive, default=1, help="studies fitted at once (processes)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--tasks", help="comma-separated tasks to fit (default: every task of the store)")
    p.set_defaults(func=cmd_calibrate)
