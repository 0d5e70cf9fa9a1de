"""Readers of the 2020 study code's log files: tolerant of their spelling, strict about their content.

The files are small CSV tables (``iteration , value , ...`` with spaces around commas and
sometimes a trailing comma), single-column rollout lists and free-text logs. A reader returns plain
numbers or raises `LayoutError` naming the file (and line) and what was expected; blank lines are
ignored. Log lines the readers do not know (training losses) are ignored; a known line that does
not parse is an error.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from zoneinfo import ZoneInfo

import numpy as np

NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
STEM = re.compile(r"\d{10}")
STUDY_YEAR = 2020
STUDY_ZONE = ZoneInfo("Europe/Amsterdam")  # where the lab PCs that named the files were


class LayoutError(ValueError):
    """A file that does not follow the layout: one sentence naming the file and what was expected."""


def sha256_of(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def parse_stem(stem: str, where: str) -> datetime:
    """A run's stem ``DDMMHHMMSS`` (local time in the lab, 2020) as an aware UTC datetime."""
    if not STEM.fullmatch(stem):
        raise LayoutError(f"{where}: {stem!r} is not a run stem; expected ten digits DDMMHHMMSS")
    day, month, hour, minute, second = (int(stem[i:i + 2]) for i in range(0, 10, 2))
    try:
        local = datetime(STUDY_YEAR, month, day, hour, minute, second, tzinfo=STUDY_ZONE)
    except ValueError as exc:
        raise LayoutError(f"{where}: stem {stem!r} is not a date and time ({exc}); expected DDMMHHMMSS") from None
    return local.astimezone(timezone.utc)


def _lines(path: Path, where: str) -> list[tuple[int, str]]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise LayoutError(f"{where}: not a text file; expected UTF-8 text") from None
    return [(i, line.strip()) for i, line in enumerate(text.splitlines(), start=1) if line.strip()]


def _fields(line: str) -> list[str]:
    parts = [p.strip() for p in line.split(",")]
    while parts and parts[-1] == "":  # a trailing comma
        parts.pop()
    return parts


@dataclass
class Table:
    """A numeric CSV table: its columns (by header name, in file order) and the source lines."""

    columns: dict[str, np.ndarray]
    lines: list[int]
    extra: list[str] = field(default_factory=list)  # columns present that the reader does not use
    irregular: list[int] = field(default_factory=list)  # lines of rows with another length than the header

    def __len__(self) -> int:
        return len(self.lines)


def read_table(path: Path, where: str, required: Sequence[str], optional: Sequence[str] = ()) -> Table:
    """A CSV of numbers with a header; ``required`` columns must be there (in any order)."""
    lines = _lines(path, where)
    expected = ", ".join([*required, *(f"[{c}]" for c in optional)])
    if not lines:
        raise LayoutError(f"{where}: empty file; expected a header line ({expected}) and one row per iteration")
    header_line, header_text = lines[0]
    header = _fields(header_text)
    missing = [c for c in required if c not in header]
    if missing:
        raise LayoutError(f"{where}:{header_line}: header {header_text!r} lacks {', '.join(missing)}; "
                          f"expected columns {expected}")
    # The old code wrote some rows in another format than its header (rows added after the teacher stopped
    # have iteration, average_reward, feedback_rate under a header of two or four columns). Such a row is
    # read by position for the required columns, which lead the header; its other values mean what the
    # header does not say and are left unknown.
    least = max(header.index(c) for c in required) + 1
    leading = header[:least] == list(required[:least]) or all(header.index(c) < least for c in required)
    values = [[] for _ in header]
    rows, irregular = [], []
    for number, line in lines[1:]:
        parts = _fields(line)
        if len(parts) < least or (len(parts) != len(header) and not leading):
            raise LayoutError(f"{where}:{number}: {len(parts)} values in {line!r}; expected {len(header)} "
                              f"({', '.join(header)})")
        regular = len(parts) == len(header)
        for j, name in enumerate(header):
            if j >= len(parts) or (not regular and j >= least):
                values[j].append(np.nan)
                continue
            try:
                value = float(parts[j])
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise LayoutError(f"{where}:{number}: {parts[j]!r} in column {name} is not a number; "
                                  f"expected finite numbers in every column")
            values[j].append(value)
        for text in parts[len(header):]:
            try:
                float(text)
            except ValueError:
                raise LayoutError(f"{where}:{number}: {text!r} is not a number; expected numbers") from None
        rows.append(number)
        if not regular:
            irregular.append(number)
    columns = {name: np.asarray(v, dtype=float) for name, v in zip(header, values, strict=True)}
    table = Table(columns, rows, [c for c in header if c not in (*required, *optional)], irregular)
    if "iteration" in columns:
        it = columns["iteration"]
        if len(it) and not np.array_equal(it, np.arange(1, len(it) + 1)):
            bad = int(np.flatnonzero(it != np.arange(1, len(it) + 1))[0])
            raise LayoutError(f"{where}:{rows[bad]}: iteration {it[bad]:g}; expected iterations 1, 2, 3, ... "
                              "(one row per episode, in order)")
    return table


def read_rollouts(path: Path, where: str) -> np.ndarray:
    """A one-column list of rollout returns under the header ``agent_rewards``."""
    return read_table(path, where, ["agent_rewards"]).columns["agent_rewards"]


@dataclass
class LoggedIteration:
    """One training episode of a TIPS / D-COACH log (or one BC training round)."""

    iteration: int
    average: float
    trials: list[float]
    teaching_return: float | None
    feedback_rate: float | None
    line: int


_EPISODE = re.compile(rf"episode_reward:\s*({NUMBER})")
_TRIAL = re.compile(rf"Background Trial:\s*(\d+),\s*reward:\s*({NUMBER})")
_ITERATION = re.compile(rf"Iteration:\s*(\d+),\s*average_reward:\s*({NUMBER})(?:,\s*feedback_rate:\s*({NUMBER}))?")


def read_learning_log(path: Path, where: str, notes: list[str] | None = None) -> list[LoggedIteration]:
    """The per-episode blocks of a learning log: the episode's return with the teacher
    (``episode_reward``, when logged), its evaluation trials and the line closing it (``Iteration: k,
    average_reward: x[, feedback_rate: y]``). Lines may run together (a missing newline). Where the
    iterations stop counting 1, 2, 3, ... (a second log appended), the rest is not read and ``notes``
    says so."""
    out: list[LoggedIteration] = []
    trials: list[float] = []
    teaching: float | None = None
    for number, line in _lines(path, where):
        for m in _EPISODE.finditer(line):
            teaching = float(m.group(1))
        for m in _TRIAL.finditer(line):
            trials.append(float(m.group(2)))
        if "Iteration:" in line:
            m = _ITERATION.search(line)
            if m is None:
                raise LayoutError(f"{where}:{number}: cannot read {line[:80]!r}; expected 'Iteration: k, "
                                  "average_reward: x[, feedback_rate: y]'")
            k = int(m.group(1))
            if k != len(out) + 1:
                if notes is not None:
                    notes.append(f"{where}:{number}: iteration {k} after {len(out)}; the log from there on is not used")
                break
            out.append(LoggedIteration(k, float(m.group(2)), trials, teaching,
                                       None if m.group(3) is None else float(m.group(3)), number))
            trials, teaching = [], None
    return out


_RUNNING = re.compile(rf"Iteration\s+(\d+):\s*average_reward:\s*({NUMBER})")


def read_running_means(path: Path, where: str) -> list[float] | None:
    """The running mean per episode of a teleoperation log (``Iteration k: average_reward: x``, k from 0);
    None when a line is something else (the log is only checked against its .csv, never needed)."""
    out = []
    for _, line in _lines(path, where):
        m = _RUNNING.search(line)
        if m is None:
            return None
        out.append(float(m.group(2)))
    return out
