"""The 2020 NASA-TLX sheet: its submissions, their duplicates, and which set each belongs to.

The sheet (``Participant Task Load Questionnaire.csv``) has one row per form submission: a
timestamp with a zone label, the task, then four blocks of the six subscales (0-10), in the order
teleoperation in action space, teleoperation in state space, D-COACH, TIPS. It has no participant
column, so a submission is matched to a set (participant, task) by time.

Duplicates. A submission with the same task and the same 24 answers as an earlier one is an exact
duplicate of it (24 equal answers by chance are out of the question); duplicates are left out of
the matching unless kept.

Matching. The gap of a submission to a set of its task is the submission's time minus the start of
the set's last run (the runs a participant did; BC runs came later). Candidates are the sets with a
gap in [`EARLIEST`, `LATEST`]: the form was filled in after the last run, most often 2-90 minutes
after its start, but the form's clock and the lab's were not the same, so a few submissions are
stamped minutes before it. Each set gets at most one submission: the assignment minimises the total
absolute gap over all submissions (exact, `scipy.optimize.linear_sum_assignment`). A submission
is ``matched`` when its set is the only free candidate, ``ambiguous`` when another candidate set of
it has no submission of its own (it could belong to either; not used), ``unmatched`` when it has no
candidate or lost all of them to closer submissions, ``duplicate`` when left out as a duplicate.

Performance. The form ran from 0 = poor to 10 = good; the standard direction (and our store) is
0 = good, high = poor, so the stored Performance rating is 10 minus the form's.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from study.importers.legacy_logs import LayoutError
from study.tlx import SUBSCALE_IDS

BLOCKS = ("teleop_action", "teleop_state", "dcoach", "tips")  # the form's order of the four parts
SUBSCALE_HEADINGS = ("Mental Demand", "Physical Demand", "Temporal Demand", "Performance", "Effort", "Frustration")
FORM_MAX = 10
EARLIEST = timedelta(minutes=-30)
LATEST = timedelta(hours=3)
ZONES = {"UTC": 0, "GMT": 0, "WET": 0, "WEST": 1, "BST": 1, "CET": 1, "CEST": 2, "EET": 2, "EEST": 3}
TASK_LABELS = {"cartpole": "cartpole", "reacher": "reacher", "lunarlander": "lunarlander"}
_STAMP = re.compile(r"(\d{4})/(\d{1,2})/(\d{1,2}) (\d{1,2}):(\d{2}):(\d{2}) ([ap]m) ([A-Z]{2,5})", re.I)


@dataclass
class Submission:
    """One row of the sheet: when, which task, the 24 answers as the form recorded them."""

    row: int  # 1-based data row (line - 1)
    line: int
    stamp: str
    submitted: datetime  # UTC
    task: str
    answers: tuple[int, ...]  # 4 blocks x 6 subscales, the form's direction
    duplicate_of: int | None = None
    status: str = ""
    set: tuple[int, str] | None = None
    gap_minutes: float | None = None
    candidates: list[dict] = field(default_factory=list)

    def ratings(self, block: int) -> dict[str, int]:
        """The block's six ratings in the standard direction (Performance: 0 = good)."""
        values = dict(zip(SUBSCALE_IDS, self.answers[6 * block:6 * block + 6], strict=True))
        values["performance"] = FORM_MAX - values["performance"]
        return values


def parse_stamp(text: str, where: str) -> datetime:
    """``2020/03/27 9:15:52 pm EET`` as UTC (the zone label as a fixed offset)."""
    m = _STAMP.fullmatch(text.strip())
    if m is None:
        raise LayoutError(f"{where}: timestamp {text!r}; expected e.g. '2020/03/27 9:15:52 pm EET'")
    year, month, day, hour, minute, second = (int(m.group(i)) for i in range(1, 7))
    zone = m.group(8).upper()
    if zone not in ZONES:
        raise LayoutError(f"{where}: time zone {zone!r}; expected one of {', '.join(ZONES)}")
    if not 1 <= hour <= 12:
        raise LayoutError(f"{where}: hour {hour} in {text!r}; expected 1-12 with am/pm")
    hour = hour % 12 + (12 if m.group(7).lower() == "pm" else 0)
    try:
        local = datetime(year, month, day, hour, minute, second, tzinfo=timezone(timedelta(hours=ZONES[zone])))
    except ValueError as exc:
        raise LayoutError(f"{where}: {text!r} is not a date ({exc})") from None
    return local.astimezone(timezone.utc)


def task_of_label(label: str, where: str) -> str:
    key = re.sub(r"[^a-z]", "", label.lower())
    if key not in TASK_LABELS:
        raise LayoutError(f"{where}: task {label!r}; expected Cart-Pole, Reacher or Lunar-Lander")
    return TASK_LABELS[key]


def read_sheet(path: Path, where: str) -> list[Submission]:
    """Every submission of the sheet, with exact duplicates marked; LayoutError naming the line otherwise."""
    text = path.read_text(encoding="utf-8-sig")
    rows = list(csv.reader(io.StringIO(text)))
    rows = [(i, r) for i, r in enumerate(rows, start=1) if any(c.strip() for c in r)]
    if not rows:
        raise LayoutError(f"{where}: empty; expected a header and one row per form submission")
    line, header = rows[0]
    header = [h.strip() for h in header]
    expected = 2 + 6 * len(BLOCKS)
    if len(header) != expected or [h for h in header[2:]] != list(SUBSCALE_HEADINGS) * len(BLOCKS):
        raise LayoutError(f"{where}:{line}: header of {len(header)} columns; expected Timestamp, the task, then "
                          f"{len(BLOCKS)} blocks of {', '.join(SUBSCALE_HEADINGS)}")
    out: list[Submission] = []
    seen: dict[tuple, int] = {}
    for k, (line, r) in enumerate(rows[1:], start=1):
        here = f"{where}:{line}"
        if len(r) != expected:
            raise LayoutError(f"{here}: {len(r)} values; expected {expected} (timestamp, task, 24 ratings)")
        answers = []
        for j, value in enumerate(r[2:]):
            try:
                rating = int(value.strip())
            except ValueError:
                rating = -1
            if not 0 <= rating <= FORM_MAX:
                raise LayoutError(f"{here}: {header[2 + j]} of block {j // 6 + 1} is {value!r}; "
                                  f"expected an integer 0-{FORM_MAX}")
            answers.append(rating)
        sub = Submission(k, line, r[0].strip(), parse_stamp(r[0], here), task_of_label(r[1], here), tuple(answers))
        key = (sub.task, sub.answers)
        if key in seen:
            sub.duplicate_of = seen[key]
        else:
            seen[key] = sub.row
        out.append(sub)
    return out


def match(submissions: Sequence[Submission], last_runs: dict[tuple[int, str], datetime],
          keep_duplicates: bool = False) -> None:
    """Give every submission its status, set, gap and candidates (in place); see the module docstring."""
    from scipy.optimize import linear_sum_assignment

    sets = sorted(last_runs)
    for s in submissions:
        s.candidates = []
        for key in sets:
            if key[1] != s.task:
                continue
            gap = s.submitted - last_runs[key]
            if EARLIEST <= gap <= LATEST:
                s.candidates.append({"participant": key[0], "task": key[1],
                                     "gap_minutes": round(gap.total_seconds() / 60, 1)})
    pool = [s for s in submissions if s.duplicate_of is None or keep_duplicates]
    for s in submissions:
        if s not in pool:
            s.status = "duplicate"
    big = 1e9
    cost = np.full((len(pool), len(sets)), big)
    for i, s in enumerate(pool):
        for c in s.candidates:
            cost[i, sets.index((c["participant"], c["task"]))] = abs(c["gap_minutes"])
    taken: dict[tuple[int, str], Submission] = {}
    if len(pool) and len(sets):
        for i, j in zip(*linear_sum_assignment(cost), strict=True):
            if cost[i, j] < big:
                pool[i].set = sets[j]
                taken[sets[j]] = pool[i]
    for s in pool:
        if s.set is None:
            s.status = "unmatched"
            continue
        s.gap_minutes = next(c["gap_minutes"] for c in s.candidates if (c["participant"], c["task"]) == s.set)
        free = [c for c in s.candidates if (c["participant"], c["task"]) != s.set
                and (c["participant"], c["task"]) not in taken]
        s.status = "ambiguous" if free else "matched"
