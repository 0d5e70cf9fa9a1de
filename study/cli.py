"""The ``study`` command. Thin: every command calls a library function.

A user mistake (a bad protocol, a refused run) prints one clear line and exits 2; Ctrl-C stops
safely and exits 130 (the same command resumes).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from study.errors import UsageError

DEFAULT_PROTOCOL = Path("protocols/demo.yaml")
console = Console(stderr=True)
out = Console()


# ---------------------------------------------------------------------------- helpers


def parse_ids(text: str, known: Sequence[int]) -> list[int]:
    """'all', or ids and ranges like '1-8,12' (each must be a participant of the protocol)."""
    if text.strip() == "all":
        return list(known)
    ids: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                ids.extend(range(lo, hi + 1))
            else:
                ids.append(int(part))
        except ValueError:
            raise UsageError(f"--participants {text!r}: expected 'all' or ids and ranges like 1-8,12") from None
    unknown = sorted(set(ids) - set(known))
    if unknown:
        raise UsageError(f"participants {unknown} are not in the protocol (it has {known[0]}-{known[-1]})")
    return sorted(set(ids))


def load(args: argparse.Namespace):
    from study.protocol import load_protocol

    protocol = load_protocol(args.protocol)
    data_dir = Path(args.data_dir) if args.data_dir else Path(protocol.data_dir)
    return protocol, data_dir


def simulated_participant(protocol, participant: int):
    from study import design
    from study.participants import SimulatedParticipant
    from tips.teachers.tlx import TlxModelParams

    seed = design.assign(protocol, participant).seed
    return SimulatedParticipant(seed=seed, teacher_params=protocol.teacher_params(participant, seed),
                                tlx_params=TlxModelParams.from_dict(protocol.simulated.tlx))


def simulate_one(protocol_path: str, data_dir: str, participant: int, max_episodes: int | None,
                 allow_change: bool) -> int:
    """Worker: run one simulated participant to the end (resuming if it has data)."""
    import torch

    from study.protocol import load_protocol
    from study.session import run_participant
    from study.store import Store

    torch.set_num_threads(1)
    protocol = load_protocol(protocol_path)
    store = Store(data_dir)
    try:
        latest = store.latest_attempt(participant)
        if latest is not None and latest["status"] == "completed":
            return participant
        run_participant(protocol, participant, simulated_participant(protocol, participant), store,
                        simulated=True, max_episodes=max_episodes, allow_protocol_change=allow_change)
    finally:
        store.close()
    return participant


# ---------------------------------------------------------------------------- commands


def cmd_run(args: argparse.Namespace) -> int:
    from study.session import run_participant
    from study.store import Store

    protocol, data_dir = load(args)
    protocol.group_of(args.participant)
    if not args.simulated:
        return run_person(args, protocol, data_dir)
    import torch

    torch.set_num_threads(1)
    store = Store(data_dir)

    def progress(kind: str, **info) -> None:
        if kind == "condition":
            console.print(f"participant {info['participant']}: [bold]{info['label']}[/] ({info['condition']})")
        elif kind == "episode":
            ev = info["evaluation"]
            console.print(f"  episode {info['episode'] + 1}: return {info['episode_return']:.1f}"
                          + (f", policy {ev:.1f}" if ev is not None else ""))

    try:
        result = run_participant(protocol, args.participant, simulated_participant(protocol, args.participant),
                                 store, simulated=True, max_episodes=args.max_episodes, redo=args.redo,
                                 allow_protocol_change=args.allow_protocol_change, progress=progress)
    finally:
        store.close()
    out.print(f"participant {result.participant} (attempt {result.attempt}) completed: "
              f"{' -> '.join(result.conditions)}; data in {data_dir}")
    return 0


def run_person(args: argparse.Namespace, protocol, data_dir: Path) -> int:
    """A person at the browser: the participant interface of `study.web`."""
    try:
        from study.web.server import run_in_browser
    except ImportError:
        raise UsageError("human sessions need the browser interface (study.web), which is not installed; "
                         "use --simulated for a simulated participant") from None
    return run_in_browser(args, protocol, data_dir)


def cmd_simulate(args: argparse.Namespace) -> int:
    from study.store import Store

    protocol, data_dir = load(args)
    ids = parse_ids(args.participants, protocol.participant_ids())
    store = Store(data_dir)  # create the database and check the protocol before starting workers
    from study.session import check_protocol

    check_protocol(store, protocol, args.allow_protocol_change)
    store.close()
    max_eps = args.max_episodes or protocol.episodes.max_per_condition
    n_conditions = len(protocol.conditions)
    planned = len(ids) * (n_conditions * max_eps + protocol.episodes.practice)
    started = time.perf_counter()
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console, transient=False) as bar:
        people = bar.add_task("participants", total=len(ids))
        episodes = bar.add_task("episodes (at most)", total=planned)
        with ProcessPoolExecutor(max_workers=args.workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(simulate_one, str(args.protocol), str(data_dir), pid, args.max_episodes,
                                   args.allow_protocol_change) for pid in ids]
            pending = set(futures)
            while pending:
                finished = {f for f in pending if f.done()}
                for f in finished:
                    f.result()  # re-raise a worker's error here
                    bar.advance(people)
                pending -= finished
                bar.update(episodes, completed=_count_episodes(data_dir, ids))
                time.sleep(0.5)
        bar.update(episodes, completed=_count_episodes(data_dir, ids))
    out.print(f"simulated {len(ids)} participants in {time.perf_counter() - started:.0f} s; data in {data_dir}")
    return 0


def _count_episodes(data_dir: Path, ids: list[int]) -> int:
    from study.store import open_readonly

    db = open_readonly(data_dir)
    try:
        marks = ",".join("?" * len(ids))
        return int(db.execute(f"SELECT COUNT(*) FROM episodes WHERE status = 'completed' AND participant IN ({marks})",
                              ids).fetchone()[0])
    finally:
        db.close()


def cmd_status(args: argparse.Namespace) -> int:
    from study.status import participant_status

    protocol, data_dir = load(args)
    rows = participant_status(protocol, data_dir)
    table = Table(title=f"{protocol.name}: {data_dir}")
    for col in ("participant", "task", "order", "attempt", *(c.id for c in protocol.conditions), "TLX", "timing"):
        table.add_column(col)
    for r in rows:
        table.add_row(str(r["participant"]), r["task"], r["order"], r["attempt"],
                      *(r["conditions"][c.id] for c in protocol.conditions), r["tlx"], r["timing"])
    out.print(table)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from study.tables import load_tables

    protocol, data_dir = load(args)
    target = Path(args.out) if args.out else data_dir / "export"
    suffix = ".csv" if args.format == "csv" else ".parquet"
    names = ["participants", "conditions", "sessions", "episodes", "evaluations", "questionnaires", "steps"]
    existing = [target / f"{n}{suffix}" for n in names if (target / f"{n}{suffix}").exists()]
    if existing and not args.overwrite:
        raise UsageError(f"{existing[0]} exists; choose another --out or pass --overwrite")
    tables = load_tables(data_dir)
    target.mkdir(parents=True, exist_ok=True)
    for name in names:
        path = target / f"{name}{suffix}"
        if args.format == "csv":
            tables[name].to_csv(path, index=False)
        else:
            tables[name].to_parquet(path, index=False)
        out.print(f"{path}  ({len(tables[name])} rows)")
    return 0


def cmd_protocols(args: argparse.Namespace) -> int:
    from study.protocol import ProtocolError, list_protocols

    table = Table()
    for col in ("file", "name", "participants", "conditions", "episodes", "status"):
        table.add_column(col)
    for path, p in list_protocols(Path(args.directory)):
        if isinstance(p, ProtocolError):
            table.add_row(str(path), "", "", "", "", f"[red]invalid[/]: {p}")
        else:
            table.add_row(str(path), p.name, str(len(p.participant_ids())),
                          ", ".join(c.id for c in p.conditions), str(p.episodes.max_per_condition), "ok")
    out.print(table)
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from study.protocol import load_protocol

    p = load_protocol(args.path)
    out.print(f"{args.path}: valid protocol {p.name!r} ({len(p.participant_ids())} participants, "
              f"{len(p.conditions)} conditions), hash {p.hash()[:12]}")
    return 0


def cmd_plan(args: argparse.Namespace) -> int:
    from study.design import plan_table, plan_warnings

    protocol, _ = load(args)
    table = Table(title=f"{protocol.name}: {protocol.counterbalancing} counterbalancing")
    for col in ("participant", "task", "sequence", "order", "seed"):
        table.add_column(col)
    for r in plan_table(protocol):
        table.add_row(str(r["participant"]), r["task"], str(r["sequence"]), r["order"], str(r["seed"]))
    out.print(table)
    for w in plan_warnings(protocol):
        console.print(f"[yellow]warning:[/] {w}")
    return 0


# ---------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="study", description="Run and analyse interactive imitation learning "
                                     "studies (TIPS, D-COACH, teleoperation).")
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--protocol", type=Path, default=Path(os.environ.get("STUDY_PROTOCOL", DEFAULT_PROTOCOL)),
                       help=f"protocol YAML (default: $STUDY_PROTOCOL or {DEFAULT_PROTOCOL})")
        p.add_argument("--data-dir", help="data directory (default: the protocol's data_dir)")

    p = sub.add_parser("run", help="run one participant through their conditions (resumes if interrupted)")
    common(p)
    p.add_argument("--participant", type=int, required=True)
    p.add_argument("--simulated", action="store_true", help="a simulated participant instead of a person")
    p.add_argument("--max-episodes", type=int, help="episodes per condition (default: the protocol's)")
    p.add_argument("--redo", action="store_true", help="run a completed participant again as a new attempt")
    p.add_argument("--allow-protocol-change", action="store_true",
                   help="run although the protocol changed; the new version is stored beside the old")
    p.add_argument("--host", default="127.0.0.1", help="address of the participant's web page (default: loopback)")
    p.add_argument("--port", type=int, default=0, help="port of the participant's web page (default: a free one)")
    p.add_argument("--no-browser", action="store_true", help="print the URL but do not open a browser")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("simulate", help="run simulated participants in parallel (each resumable)")
    common(p)
    p.add_argument("--participants", default="all", help="'all' or ids and ranges like 1-8,12")
    p.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2)))
    p.add_argument("--max-episodes", type=int, help="episodes per condition (default: the protocol's)")
    p.add_argument("--allow-protocol-change", action="store_true")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("status", help="completeness per participant and condition")
    common(p)
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("export", help="tidy tables (episodes, steps, evaluations, questionnaires)")
    common(p)
    p.add_argument("--format", choices=("csv", "parquet"), default="csv")
    p.add_argument("--out", help="directory (default: DATA_DIR/export)")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier export in the same place")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("protocols", help="list the protocols in a directory")
    p.add_argument("--directory", default="protocols")
    p.set_defaults(func=cmd_protocols)

    p = sub.add_parser("validate", help="check a protocol file")
    p.add_argument("path", type=Path)
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("plan", help="the counterbalancing assignment table")
    common(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("analyze", help="the HTML report: performance, learning curves, baselines, TLX, statistics")
    common(p)
    p.add_argument("--out", help="report directory (default: reports/<study name>)")
    p.add_argument("--skip-baselines", action="store_true", help="leave out BC* and GAIL*")
    p.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 2)))
    p.set_defaults(func=lambda a: _analysis_command("cmd_analyze", a))

    p = sub.add_parser("figures", help="the paper figures only, in a style fit for a two-column paper")
    common(p)
    p.add_argument("--out", help="report directory (default: reports/<study name>)")
    p.add_argument("--format", default="pdf,png,svg", help="comma-separated: pdf, png, svg")
    p.set_defaults(func=lambda a: _analysis_command("cmd_figures", a))
    return parser


def _analysis_command(name: str, args: argparse.Namespace) -> int:
    try:
        import analysis.cli as analysis_cli
    except ImportError:
        raise UsageError("the analysis package (analysis.cli) is not installed") from None
    return getattr(analysis_cli, name)(args)


def main(argv: Sequence[str] | None = None) -> int:
    from study.protocol import ProtocolError
    from study.session import StudyInterrupted
    from study.store import StoreError
    from study.tlx import TlxError
    from tips.tasks import TaskConfigError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (UsageError, ProtocolError, StoreError, TaskConfigError, TlxError) as exc:
        console.print(f"[red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
        return 2
    except (KeyboardInterrupt, StudyInterrupted) as exc:
        console.print(f"[yellow]stopped:[/] {escape(str(exc) or 'interrupted')}", soft_wrap=True)
        return 130


if __name__ == "__main__":
    sys.exit(main())
