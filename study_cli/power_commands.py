"""`study power`: the power of each of the report's tests for studies of N sets per task, by simulation.

The analysis (scipy, statsmodels) is imported when the command runs, not by every `study` command."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from study.errors import UsageError
from study.executors import make_executor
from study.location import DEFAULT_PROTOCOL, default_protocol, locate_study
from study.simulation import SimulationProgress
from study_cli.output import console, out
from study_cli.study_commands import add_executor_options, positive, time_left


def parse_sizes(text: str) -> list[int]:
    """'4,6,8' -> [4, 6, 8]; UsageError naming the bad entry."""
    sizes = []
    for part in (p.strip() for p in text.split(",")):
        if not part.isdigit():
            raise UsageError(f"--n {text!r}: {part!r} is not a whole number; expected e.g. 4,6,8,12,16")
        sizes.append(int(part))
    return sizes


def cmd_power(args: argparse.Namespace) -> int:
    from analysis.power import plan_power, run_power

    protocol_path = args.protocol or default_protocol()
    protocol, data_dir = locate_study(protocol_path, None)
    plan = plan_power(protocol, parse_sizes(args.n), args.studies, args.alpha, args.fresh)
    pool_dir = Path(args.data_dir) if args.data_dir else Path(f"{data_dir}-power-pool")
    report_dir = Path(args.out) if args.out else Path("reports") / protocol.name
    executor = make_executor(args.executor, args.workers, args.address, packages=("tips", "study", "analysis"))
    try:
        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      TextColumn("{task.fields[left]}"), console=console, transient=False) as bar:
            sets = bar.add_task("pool sets", total=None, left="estimating the time left")

            def show(p: SimulationProgress) -> None:
                bar.update(sets, completed=p.sets_done, total=p.sets, left=time_left(p.seconds_left))

            result = run_power(plan, pool_dir, report_dir, executor, say=lambda m: console.print(m, markup=False),
                               on_pool_progress=show)
    finally:
        executor.close()
    rate = result.pool_sets / result.pool_seconds if result.pool_seconds > 0 else float("nan")
    out.print(f"pool: {result.pool_sets} simulated sets in {escape(str(pool_dir))} "
              f"({rate:.2f} sets/s this run); {result.studies_run} studies analysed in {result.analysis_seconds:.0f} s "
              f"({plan.studies} per size, sizes {', '.join(map(str, plan.ns))}) on {executor.name}")
    print(result.csv)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add `study power` to the ``study`` parser."""
    p = sub.add_parser("power", help="power of each test of the report for N sets per task, by simulation")
    p.add_argument("--protocol", type=Path, default=None,
                   help=f"protocol YAML (default: $STUDY_PROTOCOL or {DEFAULT_PROTOCOL}); its simulated-participant "
                        "profile makes the pool")
    p.add_argument("--data-dir", help="the pool's data directory (default: the protocol's data_dir + '-power-pool')")
    p.add_argument("--n", default="4,6,8,12,16", help="study sizes (sets per task), e.g. 4,6,8,12,16")
    p.add_argument("--studies", type=positive, default=500, help="simulated studies per size (default 500)")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level of the adjusted p (default 0.05)")
    p.add_argument("--fresh", action="store_true",
                   help="simulate fresh sets for every study instead of resampling one pool (many more sets)")
    p.add_argument("--out", help="where the CSV, figures and cache go (default: reports/<study name>, the report's "
                                 "folder, so `study analyze` shows a power section)")
    add_executor_options(p)
    p.set_defaults(func=cmd_power)
