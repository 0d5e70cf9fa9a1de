"""`study analyze` and `study figures`: thin wrappers over `analysis.report`.

Progress goes to stderr; the last line on stdout is the report's path (analyze) or the figure files
(figures). Store problems raise `study.store.StoreError` and argument mistakes `study.errors.UsageError`,
which `study.cli.main` turns into one line and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from analysis import metrics
from analysis.figures import FORMATS
from analysis.load import load_study
from analysis.report import build_report, compute_metrics, default_progress, make_figures
from study.cli import load
from study.errors import UsageError


def cmd_analyze(args: argparse.Namespace) -> int:
    """Write the HTML report (figures, tables, statistics) and print its path."""
    if getattr(args, "workers", 1) < 1:
        raise UsageError(f"--workers {args.workers}: expected at least 1")
    protocol, data_dir = load(args)
    report = build_report(data_dir, protocol, args.out, skip_baselines=args.skip_baselines,
                          workers=getattr(args, "workers", 2), progress=default_progress)
    for warning in report.notes:
        print(f"note: {warning}", file=sys.stderr)
    timings = ", ".join(f"{k} {v:.1f} s" for k, v in report.timings.items())
    print(f"done ({timings})", file=sys.stderr)
    print(report.path)
    return 0


def parse_formats(text: str) -> list[str] | None:
    """'pdf,png,svg' -> ['pdf', 'png', 'svg']; None if any is not one of `FORMATS`."""
    formats = [f.strip().lower().lstrip(".") for f in text.split(",") if f.strip()]
    if not formats or any(f not in FORMATS for f in formats):
        return None
    return list(dict.fromkeys(formats))


def cmd_figures(args: argparse.Namespace) -> int:
    """Write the paper figures only (BC* / GAIL* from an earlier `study analyze` of the same place, if any)."""
    formats = parse_formats(args.format)
    if formats is None:
        raise UsageError(f"--format {args.format!r}: expected a comma-separated list of {', '.join(FORMATS)}")
    protocol, data_dir = load(args)
    default_progress(f"reading {Path(data_dir) / 'study.db'}")
    data = load_study(data_dir, protocol)
    out = Path(args.out) if args.out else Path("reports") / data.protocol.name
    m = compute_metrics(data)
    cached = out / "tables" / "baselines.csv"
    baselines, note = None, ""
    if cached.exists():
        frame = pd.read_csv(cached)
        if len(frame) and {"participant", "method", "status", "normalised_return", "task"} <= set(frame.columns):
            baselines = frame
            default_progress(f"BC* and GAIL* from {cached}")
    if baselines is None:
        note = "BC* and GAIL* are not shown: run `study analyze` (without --skip-baselines) first."
        default_progress(note)
    m["performance"] = metrics.performance_long(m["summary"], baselines)
    blocks = make_figures(data, m, out / "figures", note, formats)
    for warning in data.warnings:
        print(f"note: {warning}", file=sys.stderr)
    for block in blocks:
        for path in block.files:
            print(out / path)
    return 0
