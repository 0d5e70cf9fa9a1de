"""The commands that bring data recorded elsewhere into a study store: ``study import FORMAT PATH``."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from rich.markup import escape

from study.importers.tips2020 import import_tips2020
from study_cli.output import out


def cmd_import_tips2020(args: argparse.Namespace) -> int:
    """Import a Human_Trials-style folder of the 2020 TIPS study and print what was imported and skipped."""
    result = import_tips2020(args.path, args.data_dir, keep_duplicate_tlx=args.keep_duplicate_tlx,
                             reimport=args.reimport)
    if result.unchanged:
        out.print(f"{escape(str(args.path))} is already imported unchanged (import {result.import_id}); "
                  f"nothing written in {escape(str(result.data_dir))}", soft_wrap=True)
        return 0
    c = result.counts
    out.print(f"imported {escape(str(args.path))} into {escape(str(result.data_dir))} (import {result.import_id}) "
              f"in {result.seconds:.1f} s: {c.get('sets', 0)} sets, {c.get('episodes', 0)} episodes, "
              f"{c.get('steps', 0)} steps, {c.get('BC runs', 0)} BC runs; files: {c.get('files imported', 0)} "
              f"imported, {c.get('files skipped', 0)} skipped", soft_wrap=True)
    tlx = {k.removeprefix("TLX "): v for k, v in c.items() if k.startswith("TLX ")}
    if tlx:
        out.print("NASA-TLX submissions: " + ", ".join(f"{v} {k}" for k, v in sorted(tlx.items())), soft_wrap=True)
    reasons = Counter(reason for _, reason in result.skipped)
    for reason, n in reasons.most_common():
        out.print(f"skipped {n} file{'s' if n != 1 else ''}: {escape(reason)}", highlight=False, soft_wrap=True)
    if args.verbose:
        for note in result.notes:
            out.print(f"note: {escape(note)}", highlight=False, soft_wrap=True)
    elif result.notes:
        out.print(f"{len(result.notes)} notes on the data (--verbose lists them; the report's data quality "
                  "section shows them)", soft_wrap=True)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add this group's sub-commands to the ``study`` parser."""
    p = sub.add_parser("import", help="import data recorded elsewhere into a study store")
    formats = p.add_subparsers(dest="format", required=True)
    t = formats.add_parser("tips2020", help="the 2020 TIPS human trials (a Human_Trials-style folder)")
    t.add_argument("path", type=Path, help="the folder (P1/, P2/, ..., Participant Task Load Questionnaire.csv)")
    t.add_argument("--data-dir", required=True, help="the study store to write (a new directory)")
    t.add_argument("--keep-duplicate-tlx", action="store_true",
                   help="match exact duplicate questionnaire submissions like any other (default: left out)")
    t.add_argument("--reimport", action="store_true",
                   help="import changed files as new attempts of every set (the old attempts are kept)")
    t.add_argument("--verbose", action="store_true", help="print every note on the data")
    t.set_defaults(func=cmd_import_tips2020)
