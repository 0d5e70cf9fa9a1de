"""Is the demo study's data the same as before a change? `study simulate` + `study export` on demo.yaml.

Runs the real CLI on `protocols/demo.yaml` into a temporary data directory, exports every table as
CSV, drops what depends on the clock or the machine (times, host, pid, code version, step timing)
and compares a digest of each table with the reference in `benchmarks/demo_export.json` (over the
reference's columns: a column added since is listed, not a difference).
A refactoring must leave every digest as it was; a change of defaults changes them on purpose, and
`--record` then writes the new reference (say so in the commit).

    python -m benchmarks.demo_export            # compare; exit 1 if any table differs
    python -m benchmarks.demo_export --record   # write the reference

The digests depend on the numeric libraries (torch, numpy, mujoco, Box2D) and the CPU: the
reference records their versions, and a comparison on another set of versions says so.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

from benchmarks.common import CLOCK_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(__file__).with_suffix(".json")
TABLES = ("participants", "conditions", "sessions", "episodes", "evaluations", "questionnaires", "steps")
def environment() -> dict[str, str]:
    import Box2D  # noqa: F401
    import mujoco
    import numpy
    import torch

    return {"python": platform.python_version(), "machine": platform.machine(), "torch": torch.__version__,
            "numpy": numpy.__version__, "mujoco": mujoco.__version__}


def run_demo(workdir: Path, workers: int) -> Path:
    env = dict(os.environ, MUJOCO_GL="egl", SDL_VIDEODRIVER="dummy", OMP_NUM_THREADS="1")
    data, export = workdir / "data", workdir / "export"
    for args in (["simulate", "--protocol", "protocols/demo.yaml", "--data-dir", str(data), "--workers", str(workers)],
                 ["export", "--protocol", "protocols/demo.yaml", "--data-dir", str(data), "--format", "csv",
                  "--out", str(export)]):
        subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env, check=True,
                       stdout=subprocess.DEVNULL)
    return export


def digests(export: Path, columns: dict[str, list[str]] | None = None) -> dict[str, dict[str, object]]:
    """Per table: rows, the columns kept, and the sha256 of the table without clock columns.

    With ``columns`` (the reference's, per table) the digest is of those columns in that order, so
    a column added since the reference leaves it comparable (and ``added`` names it); a column the
    reference has and the export lacks makes the digest differ."""
    out: dict[str, dict[str, object]] = {}
    for name in TABLES:
        frame = pd.read_csv(export / f"{name}.csv")
        frame = frame[[c for c in frame.columns if c not in CLOCK_COLUMNS]]
        added: list[str] = []
        if columns is not None and name in columns:
            added = [c for c in frame.columns if c not in columns[name]]
            frame = frame.reindex(columns=columns[name])
        # rows in a fixed order: with several workers, rows written in parallel (sessions) get ids in any order
        frame = frame.sort_values(list(frame.columns), kind="stable").reset_index(drop=True)
        buffer = io.StringIO()
        frame.to_csv(buffer, index=False)
        out[name] = {"rows": len(frame), "columns": list(frame.columns), "added": added,
                     "sha256": hashlib.sha256(buffer.getvalue().encode()).hexdigest()}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help="write the reference instead of comparing")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="copy the export here (to diff two runs by hand)")
    parser.add_argument("--from-export", type=Path, help="digest this earlier export instead of running the demo")
    args = parser.parse_args(argv)
    reference = None if args.record else json.loads(REFERENCE.read_text())
    with tempfile.TemporaryDirectory() as tmp:
        export = args.from_export or run_demo(Path(tmp), args.workers)
        now = digests(export, None if reference is None else {n: t["columns"] for n, t in reference["tables"].items()})
        if args.keep:
            args.keep.mkdir(parents=True, exist_ok=True)
            for name in TABLES:
                (args.keep / f"{name}.csv").write_bytes((export / f"{name}.csv").read_bytes())
    env = environment()
    if reference is None:
        for table in now.values():
            table.pop("added")
        REFERENCE.write_text(json.dumps({"environment": env, "tables": now}, indent=2) + "\n")
        print(f"wrote {REFERENCE}")
        return 0
    if reference["environment"] != env:
        print(f"note: the reference was recorded with {reference['environment']}, this run has {env}")
    print("| table | rows (reference) | rows (now) | identical (the reference's columns) | columns added since |")
    print("|---|---|---|---|---|")
    same = True
    for name in TABLES:
        ref, cur = reference["tables"][name], now[name]
        equal = ref["sha256"] == cur["sha256"]
        same &= equal
        print(f"| {name} | {ref['rows']} | {cur['rows']} | {'yes' if equal else 'NO'} | "
              f"{', '.join(cur['added']) or '-'} |")
    print("demo export identical to the reference" if same else "FAIL: the demo export differs from the reference")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
