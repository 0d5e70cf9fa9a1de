"""``study``: the parser made of the command groups, and how errors end a command.

A user mistake (a bad protocol, a refused run) prints one clear line and exits 2; Ctrl-C stops
safely and exits 130 (the same command resumes).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rich.markup import escape

from study.errors import UsageError
from study.importers.legacy_logs import LayoutError
from study.protocol import ProtocolError
from study.session import StudyInterrupted
from study.store import StoreError
from study.tlx import TlxError
from study_cli import analysis_commands, import_commands, power_commands, study_commands
from study_cli.output import console
from tips.tasks import TaskConfigError

GROUPS = (study_commands, import_commands, analysis_commands, power_commands)
USER_ERRORS = (UsageError, ProtocolError, StoreError, TaskConfigError, TlxError, LayoutError)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="study", description="Run and analyse interactive imitation learning "
                                     "studies (TIPS, D-COACH, teleoperation).")
    sub = parser.add_subparsers(dest="command", required=True)
    for group in GROUPS:
        group.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except USER_ERRORS as exc:
        console.print(f"[red]error:[/] {escape(str(exc))}", soft_wrap=True)
        return 2
    except (KeyboardInterrupt, StudyInterrupted) as exc:
        console.print(f"[yellow]stopped:[/] {escape(str(exc) or 'interrupted')}", soft_wrap=True)
        return 130


if __name__ == "__main__":
    sys.exit(main())
