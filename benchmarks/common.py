"""Shared bits of the benchmark scripts: thread settings, tables, JSON output."""

from __future__ import annotations

import json
import os
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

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
