"""Simulated participants' profiles: teacher parameters per task and feedback space, and a file that holds them.

A protocol's ``simulated`` section names a profile:

- ``profile: oracle`` (the default): every simulated teacher is ``simulated.teacher`` with the
  ``variation`` drawn per participant; action-space teachers follow the expert controller's action
  (the COACH papers' simulated teacher);
- ``profile: <file>.yaml``: a profile file, relative to the protocol file or absolute (e.g. the one
  ``study calibrate`` writes). It holds, per task, one teacher for each feedback space - the same
  perception and motor parameters for teleoperation and for corrective teaching in that space -
  with their spread between people, the NASA-TLX response model, and how it was fitted.

A profile file::

    calibration: {...}          # provenance: data, seed, budget, loss (free-form, recorded)
    tlx: {...}                  # NASA-TLX model for every task (optional)
    tasks:
      cartpole:
        state:  {teacher: {...}, variation: {field: [low, high]}}
        action: {teacher: {...}, variation: {...}}
        tlx: {...}              # the task's NASA-TLX model (over the file's)

When a protocol is loaded, the file is read once and its content put into ``simulated`` (the
protocol's hash covers it, and the store keeps the expanded text, so a stored protocol never
depends on a file that may change).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from study.protocol_errors import FieldErrors, Issue, ProtocolError, describe_errors, show, unknown
from tips.seeding import stable_hash
from tips.tasks import TASKS
from tips.teachers import TeacherParams
from tips.teachers.tlx import TlxModelParams

ORACLE = "oracle"
SPACES = ("state", "action")
MAX_PROFILE_BYTES = 256 * 1024


def _teacher_field_kinds() -> dict[str, str]:
    """Numeric TeacherParams fields -> 'int' or 'float' (those a variation may draw)."""
    kinds = {}
    for f in dataclasses.fields(TeacherParams):
        first = str(f.type).split("|")[0].strip()
        if first in ("int", "float"):
            kinds[f.name] = first
    return kinds


TEACHER_VARIATION_FIELDS: dict[str, str] = _teacher_field_kinds()


def draw_teacher(teacher: dict[str, Any], variation: dict[str, Any], seed: int, participant: int) -> TeacherParams:
    """``teacher`` with each ``variation`` field drawn uniformly from [low, high] (integers for integer
    fields) by a stream of (``seed``, ``participant``, the field's name) alone."""
    values = dict(teacher)
    for name, (low, high) in sorted(variation.items()):
        rng = np.random.default_rng(np.random.SeedSequence(
            [seed, participant, stable_hash("teacher-variation"), stable_hash(name)]))
        if TEACHER_VARIATION_FIELDS[name] == "int":
            values[name] = int(rng.integers(low, high, endpoint=True))
        else:
            values[name] = float(rng.uniform(low, high))
    return TeacherParams.from_dict(values)


def settings_issues(kind: Any, values: dict[str, Any], where: tuple[Any, ...]) -> list[tuple[tuple[Any, ...], str]]:
    """The located, worded problems of ``kind.from_dict(values)`` (TeacherParams, TlxModelParams); [] if none."""
    try:
        kind.from_dict(values)
    except FieldErrors as exc:
        return [((*where, *loc), msg) for loc, msg in exc.items]
    except ValidationError as exc:
        return [((*where, *loc), msg) for loc, msg, _ in describe_errors(exc, kind)]
    return []


def teacher_issues(teacher: dict[str, Any], variation: dict[str, Any],
                   base: dict[str, Any] | None = None) -> list[tuple[tuple[Any, ...], str]]:
    """Problems of a teacher (over ``base``) and its per-participant ``variation`` ({field: [low, high]})."""
    base = base or {}
    fields = list(TeacherParams.fields())
    issues = [(("teacher", k, "[key]"), unknown("teacher parameter", k, fields)) for k in teacher if k not in fields]
    if issues:
        return issues
    issues = settings_issues(TeacherParams, {**base, **teacher}, ("teacher",))
    base_ok = not issues
    allowed = list(TEACHER_VARIATION_FIELDS)
    for name, bounds in variation.items():
        loc = ("variation", name)
        if name not in TEACHER_VARIATION_FIELDS:
            issues.append((loc + ("[key]",), unknown("numeric teacher parameter", name, allowed)))
            continue
        kind = TEACHER_VARIATION_FIELDS[name]
        numbers = isinstance(bounds, list) and len(bounds) == 2 and all(
            isinstance(b, (int, float)) and not isinstance(b, bool) and math.isfinite(b) for b in bounds)
        if not numbers or (kind == "int" and not all(isinstance(b, int) for b in bounds)):
            issues.append((loc, f"got {show(bounds)}; expected [low, high] with two "
                                f"{'integers' if kind == 'int' else 'numbers'}"))
        elif bounds[0] > bounds[1]:
            issues.append((loc, f"{bounds!r} has low > high; expected [low, high] with low <= high"))
        elif base_ok:
            for b in bounds:
                problems = settings_issues(TeacherParams, {**base, **teacher, name: b}, ())
                if problems:
                    issues.append((loc, f"bound {b!r} is not allowed: {problems[0][1]}"))
                    break
    return issues


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class SpaceProfile(_Model):
    """The teacher of one task and feedback space: its parameters and their spread between people."""

    teacher: dict[str, Any] = {}
    variation: dict[str, Any] = {}

    @model_validator(mode="after")
    def _valid(self) -> SpaceProfile:
        issues = teacher_issues(self.teacher, self.variation)
        if issues:
            raise FieldErrors(issues)
        return self


class TaskProfile(_Model):
    """One task's teachers (state and action space) and NASA-TLX model."""

    state: SpaceProfile = SpaceProfile()
    action: SpaceProfile = SpaceProfile()
    tlx: dict[str, Any] = {}

    @model_validator(mode="after")
    def _valid(self) -> TaskProfile:
        issues = settings_issues(TlxModelParams, self.tlx, ("tlx",))
        if issues:
            raise FieldErrors(issues)
        return self


def task_profile_issues(tasks: dict[str, Any]) -> list[tuple[tuple[Any, ...], str]]:
    """Unknown task names among the keys of a profile's ``tasks``."""
    return [((name, "[key]"), unknown("task", name, list(TASKS))) for name in tasks if name not in TASKS]


class Profile(_Model):
    """The content of a profile file (see the module docstring)."""

    calibration: dict[str, Any] = {}
    tlx: dict[str, Any] = {}
    tasks: dict[str, TaskProfile] = {}

    @model_validator(mode="after")
    def _valid(self) -> Profile:
        issues = [(("tasks", *loc), msg) for loc, msg in task_profile_issues(dict(self.tasks))]
        issues += settings_issues(TlxModelParams, self.tlx, ("tlx",))
        if issues:
            raise FieldErrors(issues)
        return self


def load_profile(path: Path) -> dict[str, Any]:
    """The validated content of a profile file as plain data; ProtocolError naming the file otherwise."""
    source = str(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ProtocolError([Issue("", f"cannot read the simulated participants' profile: "
                                       f"{exc.strerror or exc}", source)]) from None
    if len(raw) > MAX_PROFILE_BYTES:
        raise ProtocolError([Issue("", f"the file has {len(raw)} bytes; a profile has at most {MAX_PROFILE_BYTES}",
                                   source, 1, 1)])
    try:
        data = yaml.safe_load(raw.decode("utf-8"))
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ProtocolError([Issue("", f"not a readable YAML profile: {exc}", source, 1, 1)]) from None
    if not isinstance(data, dict):
        raise ProtocolError([Issue("", f"the top level is {show(data)}; expected a mapping with 'tasks'",
                                   source, 1, 1)])
    try:
        Profile.model_validate(data)
    except FieldErrors as exc:
        raise ProtocolError([Issue(".".join(str(p) for p in loc if p != "[key]"), msg, source)
                             for loc, msg in exc.items]) from None
    except ValidationError as exc:
        raise ProtocolError([Issue(".".join(str(p) for p in loc if p != "[key]"), msg, source)
                             for loc, msg, _ in describe_errors(exc, Profile)]) from None
    return data


def expand(data: dict[str, Any], protocol_path: str | None, source: str) -> dict[str, Any]:
    """The protocol's raw data with a ``simulated.profile`` file read into ``simulated``
    (``per_task``, ``calibration``, ``tlx``); unchanged for ``oracle`` or an already expanded profile."""
    simulated = data.get("simulated")
    if not isinstance(simulated, dict):
        return data
    name = simulated.get("profile", ORACLE)
    if not isinstance(name, str) or name == ORACLE or "per_task" in simulated:
        return data
    if protocol_path is None and not Path(name).is_absolute():
        raise ProtocolError([Issue("simulated.profile", f"profile file {name!r} can only be read for a protocol "
                                                        "file (its path is relative to the protocol) or as an "
                                                        "absolute path", source)])
    base = Path(protocol_path).parent if protocol_path is not None else Path()
    content = load_profile(base / name)  # an absolute name stays itself
    expanded = dict(simulated)
    expanded["per_task"] = content.get("tasks", {})
    expanded["calibration"] = content.get("calibration", {})
    if content.get("tlx"):
        expanded["tlx"] = {**content["tlx"], **simulated.get("tlx", {})}
    return {**data, "simulated": expanded}
