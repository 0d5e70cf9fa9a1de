"""Shared bits of the benchmark scripts: import order, thread settings, tables, JSON output.

Import this first in every script. ``benchmarks/study.py`` has the name of the `study` package,
and a script's own folder comes first on ``sys.path``: so the package is imported here with this
folder off the path, and the folder is put back at the end.
"""

from __future__ import annotations

import json
import os
import platform
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
import study  # noqa: E402, F401  (the package, not benchmarks/study.py)

sys.path.append(str(_HERE))

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")


def single_thread() -> None:
    """One torch thread, as a session runs: timings and results do not depend on the core count."""
    import torch

    torch.set_num_threads(1)


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table (pastes into an issue note as it is)."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |" for row in cells]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def write_json(path: Path, payload: dict[str, Any]) -> None:
    payload = {"machine": {"python": platform.python_version(), "processor": platform.processor(),
                           "cpus": os.cpu_count()}, **payload}
    path.write_text(json.dumps(payload, indent=2))
    print(f"\nwrote {path}")
