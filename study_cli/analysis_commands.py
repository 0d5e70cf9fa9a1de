"""The commands that read a study: analyze (the HTML report) and figures (the paper figures only).

Progress goes to stderr; the last line on stdout is the report's path (analyze) or the figure files
(figures).
"""

from __future__ import annotations

import argparse

from analysis.figures import FORMATS, parse_formats
from analysis.report import build_report, write_paper_figures
from study.errors import UsageError
from study.executors import make_executor
from study.location import locate_study
from study_cli.output import console
from study_cli.study_commands import add_executor_options, add_study_options


def progress(message: str) -> None:
    console.print(message, markup=False)


def cmd_analyze(args: argparse.Namespace) -> int:
    """Write the HTML report (figures, tables, statistics) and print its path."""
    protocol, data_dir = locate_study(args.protocol, args.data_dir)
    executor = None
    if not args.skip_baselines and (args.executor != "process" or args.address is not None):
        executor = make_executor(args.executor, args.workers, args.address, packages=("tips", "study", "analysis"))
    try:
        report = build_report(data_dir, protocol, args.out, skip_baselines=args.skip_baselines,
                              workers=args.workers, progress=progress, executor=executor)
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
    formats = parse_formats(args.format)
    if formats is None:
        raise UsageError(f"--format {args.format!r}: expected a comma-separated list of {', '.join(FORMATS)}")
    protocol, data_dir = locate_study(args.protocol, args.data_dir)
    files, notes = write_paper_figures(data_dir, protocol, args.out, formats, progress=progress)
    for note in notes:
        progress(f"note: {note}")
    for path in files:
        print(path)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add this group's sub-commands to the ``study`` parser."""
    p = sub.add_parser("analyze", help="the HTML report: performance, learning curves, baselines, TLX, statistics")
    add_study_options(p)
    p.add_argument("--out", help="report directory (default: reports/<study name>)")
    p.add_argument("--skip-baselines", action="store_true", help="leave out BC* and GAIL*")
    add_executor_options(p)  # where BC* and GAIL* train
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("figures", help="the paper figures only, in a style fit for a two-column paper")
    add_study_options(p)
    p.add_argument("--out", help="report directory (default: reports/<study name>)")
    p.add_argument("--format", default="pdf,png,svg", help="comma-separated: pdf, png, svg")
    p.set_defaults(func=cmd_figures)
