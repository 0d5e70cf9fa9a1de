"""The commands that run a study: run, simulate, status, export, protocols, validate, plan."""

from __future__ import annotations

import argparse
import os
import re
from collections.abc import Callable
from pathlib import Path

from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from study.design import plan_table, plan_warnings
from study.errors import UsageError
from study.executors import EXECUTORS, make_executor
from study.export import FORMATS, export_tables
from study.location import DEFAULT_PROTOCOL, default_protocol, locate_study
from study.protocol import MAX_EPISODES, MAX_PARTICIPANT_ID, ProtocolError, list_protocols, load_protocol
from study.simulation import SimulationProgress, run_simulated, simulate
from study.status import participant_status
from study_cli.output import console, out, print_progress, say


def add_study_options(p: argparse.ArgumentParser) -> None:
    """--protocol and --data-dir, as every command on a study takes them."""
    p.add_argument("--protocol", type=Path, default=None,
                   help=f"protocol YAML (default: the protocol stored in --data-dir if given, else "
                        f"$STUDY_PROTOCOL or {DEFAULT_PROTOCOL})")
    p.add_argument("--data-dir", help="data directory (default: the protocol's data_dir)")


def bounded(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer of ASCII digits in [low, high] (no other script's digits, no '_')."""
    def parse(text: str) -> int:
        if not re.fullmatch(r"[0-9]{1,12}", text.strip(), re.ASCII):
            raise argparse.ArgumentTypeError(f"{text[:20]!r} is not an integer; expected one in [{low}, {high}]")
        value = int(text)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} is not allowed; expected an integer in [{low}, {high}]")
        return value

    return parse


positive = bounded(1, MAX_EPISODES)


# ---------------------------------------------------------------------------- commands


def cmd_run(args: argparse.Namespace) -> int:
    protocol, data_dir = locate_study(args.protocol, args.data_dir)
    protocol.tasks_of(args.participant)
    if args.task is not None:
        protocol.group_index(args.participant, args.task)
    options = {"task": args.task, "max_episodes": args.max_episodes, "redo": args.redo,
               "allow_protocol_change": args.allow_protocol_change, "progress": print_progress}
    if args.simulated:
        result = run_simulated(protocol, data_dir, args.participant, **options)
    else:
        try:
            from study.web.server import run_in_browser
        except ImportError:
            raise UsageError("human sessions need the browser interface (study.web), which is not installed; "
                             "use --simulated for a simulated participant") from None
        result = run_in_browser(protocol, data_dir, args.participant, host=args.host, port=args.port,
                                open_browser=not args.no_browser, say=say, **options)
    out.print(f"participant {result.participant}, {escape(result.task)} (attempt {result.attempt}) completed: "
              f"{escape(' -> '.join(result.conditions))}; data in {escape(str(data_dir))}")
    return 0


def add_executor_options(p: argparse.ArgumentParser) -> None:
    """--workers, --executor and --address, as every command that runs many jobs takes them."""
    p.add_argument("--workers", type=bounded(1, 256), default=max(1, (os.cpu_count() or 2)),
                   help="processes of the process executor (default: this machine's cores)")
    p.add_argument("--executor", choices=EXECUTORS, default="process",
                   help="process: a pool on this machine; ray: a Ray cluster (pip install -e .[ray])")
    p.add_argument("--address", help="the Ray cluster (e.g. 10.0.0.5:6379; default $RAY_ADDRESS or a private "
                                     "cluster on this machine)")


def time_left(seconds: float | None) -> str:
    """'about 3 min left' (or 'estimating the time left' before the first set has finished)."""
    if seconds is None:
        return "estimating the time left"
    return f"about {seconds:.0f} s left" if seconds < 120 else f"about {seconds / 60:.0f} min left"


def cmd_simulate(args: argparse.Namespace) -> int:
    if args.protocol is None and args.data_dir is not None:
        raise UsageError("study simulate needs the protocol file (--protocol): its workers load it")
    protocol_path = args.protocol or default_protocol()
    protocol, data_dir = locate_study(protocol_path, args.data_dir)
    ids = protocol.select_participants(args.participants)
    n_sets = sum(p in set(ids) for p, _ in protocol.sets())
    executor = make_executor(args.executor, args.workers, args.address)
    try:
        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      TextColumn("{task.fields[left]}"), console=console, transient=False) as bar:
            people = bar.add_task("sets", total=n_sets, left="estimating the time left")
            episodes = bar.add_task("episodes done", total=None, left="")

            def show(p: SimulationProgress) -> None:
                bar.update(people, completed=p.sets_done, left=time_left(p.seconds_left))
                bar.update(episodes, completed=p.episodes_done)

            seconds = simulate(protocol_path, data_dir, ids, executor=executor, max_episodes=args.max_episodes,
                               allow_protocol_change=args.allow_protocol_change, on_progress=show)
    finally:
        executor.close()
    out.print(f"simulated {len(ids)} participants ({n_sets} sets) in {seconds:.0f} s on {executor.name} "
              f"({executor.workers} at once); data in {escape(str(data_dir))}")
    return 0


def cmd_status(args: argparse.Namespace) -> int:
    protocol, data_dir = locate_study(args.protocol, args.data_dir)
    rows = participant_status(protocol, data_dir)
    table = Table(title=escape(f"{protocol.name}: {data_dir}"))
    for col in ("participant", "task", "order", "attempt", *(c.id for c in protocol.conditions), "TLX", "timing"):
        table.add_column(col)
    for r in rows:
        table.add_row(str(r["participant"]), r["task"], r["order"], r["attempt"],
                      *(r["conditions"][c.id] for c in protocol.conditions), r["tlx"], r["timing"])
    out.print(table)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    _, data_dir = locate_study(args.protocol, args.data_dir)
    target = Path(args.out) if args.out else data_dir / "export"
    for path, rows in export_tables(data_dir, target, args.format, overwrite=args.overwrite):
        out.print(f"{escape(str(path))}  ({rows} rows)")
    return 0


def cmd_protocols(args: argparse.Namespace) -> int:
    table = Table()
    for col in ("file", "name", "participants", "conditions", "episodes", "status"):
        table.add_column(col)
    for path, p in list_protocols(Path(args.directory)):
        if isinstance(p, ProtocolError):
            table.add_row(escape(str(path)), "", "", "", "", f"[red]invalid[/]: {escape(str(p))}")
        else:
            table.add_row(escape(str(path)), p.name, str(len(p.participant_ids())),
                          ", ".join(c.id for c in p.conditions), str(p.episodes.max_per_condition), "ok")
    out.print(table)
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    p = load_protocol(args.path)
    n, sets = len(p.participant_ids()), len(p.sets())
    people = f"{n} participants" + (f" in {sets} sets" if sets != n else "")
    out.print(escape(f"{args.path}: valid protocol {p.name!r} ({people}, "
                     f"{len(p.conditions)} conditions), hash {p.hash()[:12]}"))
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    protocol, _ = locate_study(args.protocol, args.data_dir)
    table = Table(title=f"{protocol.name}: {protocol.counterbalancing} counterbalancing")
    for col in ("participant", "task", "sequence", "order", "seed"):
        table.add_column(col)
    for r in plan_table(protocol):
        table.add_row(str(r["participant"]), r["task"], str(r["sequence"]), r["order"], str(r["seed"]))
    out.print(table)
    for w in plan_warnings(protocol):
        console.print(f"[yellow]warning:[/] {escape(w)}")
    return 0


# ---------------------------------------------------------------------------- parsers


def register(sub: argparse._SubParsersAction) -> None:
    """Add this group's sub-commands to the ``study`` parser."""
    p = sub.add_parser("run", help="run one participant through their conditions (resumes if interrupted)")
    add_study_options(p)
    p.add_argument("--participant", type=bounded(1, MAX_PARTICIPANT_ID), required=True)
    p.add_argument("--task", help="the set to run, for a participant who does several tasks "
                                  "(default: their next unfinished set)")
    p.add_argument("--simulated", action="store_true", help="a simulated participant instead of a person")
    p.add_argument("--max-episodes", type=positive, help="episodes per condition (default: the protocol's)")
    p.add_argument("--redo", action="store_true", help="run a completed participant again as a new attempt")
    p.add_argument("--allow-protocol-change", action="store_true",
                   help="run although the protocol changed; the new version is stored beside the old")
    p.add_argument("--host", default="127.0.0.1", help="address of the participant's web page (default: loopback)")
    p.add_argument("--port", type=bounded(0, 65_535), default=0,
                   help="port of the participant's web page (default: a free one)")
    p.add_argument("--no-browser", action="store_true", help="print the URL but do not open a browser")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("simulate", help="run every set of simulated participants in parallel (each resumable)")
    add_study_options(p)
    p.add_argument("--participants", default="all", help="'all' or ids and ranges like 1-8,12")
    add_executor_options(p)
    p.add_argument("--max-episodes", type=positive, help="episodes per condition (default: the protocol's)")
    p.add_argument("--allow-protocol-change", action="store_true")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("status", help="completeness per set (participant, task) and condition")
    add_study_options(p)
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("export", help="tidy tables (episodes, steps, evaluations, questionnaires, events)")
    add_study_options(p)
    p.add_argument("--format", choices=tuple(FORMATS), default="csv")
    p.add_argument("--out", help="directory (default: DATA_DIR/export)")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier export in the same place")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("protocols", help="list the protocols in a directory")
    p.add_argument("--directory", default="protocols")
    p.set_defaults(func=cmd_protocols)

    p = sub.add_parser("validate", help="check a protocol file")
    p.add_argument("path", type=Path)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("plan", help="the counterbalancing assignment table, one row per set (participant, task)")
    add_study_options(p)
    p.set_defaults(func=cmd_plan)
