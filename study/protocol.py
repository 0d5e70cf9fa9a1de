"""The study protocol: a YAML file, validated into a `Protocol` (pydantic v2).

`load_protocol(path)` reads a file; `parse_protocol(text, source)` a string. Every problem is a
`ProtocolError` whose message names the file, line and column (1-based) of the offending key or
value, the field path and what is allowed, e.g.::

    protocols/demo.yaml:12:3: episodes.max_episodes_per_condition: unknown field
    'max_episodes_per_condition'; did you mean 'max_per_condition'? allowed: max_per_condition, ...

Locating and wording the errors is `study.protocol_errors`' job; checks here that span fields (a
task override, a teacher parameter, colliding participant ids) raise its `FieldErrors` with the exact
sub-paths, so they are located as precisely as plain field errors.

Design: each `TaskGroup` is the participants of one task; the unit of data and analysis is the set
(participant, task). A participant usually does one task (between-subject in task) but may do
several: groups of different tasks may name the same ids, and each of that person's sets has its
own order and seed. Within a set the design is within-subject in condition (every condition, in a
counterbalanced order: see `study.design`). Relative paths (``data_dir``) are relative to the
current working directory of the process that runs the study, not to the protocol file.
"""

from __future__ import annotations

import codecs
import dataclasses
import hashlib
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from study.protocol_errors import (
    PATTERN_HELP,
    FieldErrors,
    Issue,
    ProtocolError,
    describe_errors,
    duplicate_keys,
    place,
    show,
    unknown,
    visible_fields,
)
from study.teacher_profile import (
    ORACLE,
    SPACES,
    TEACHER_VARIATION_FIELDS,
    TaskProfile,
    draw_teacher,
    expand,
    settings_issues,
    task_profile_issues,
    teacher_issues,
)
from tips.agents import METHOD_NAMES, METHODS
from tips.tasks import TASKS, Task, build_task, get_task
from tips.teachers import TeacherParams, teacher_space
from tips.teachers.tlx import TlxModelParams

SLUG = r"^[a-z0-9][a-z0-9-]*$"
CONDITION_ID = r"^[a-z0-9][a-z0-9_-]*$"
PATTERN_HELP.update({
    SLUG: "lowercase letters, digits and '-', starting with a letter or digit (e.g. 'my-study')",
    CONDITION_ID: "lowercase letters, digits, '_' and '-', starting with a letter or digit (e.g. 'tips')",
})

MethodName = Literal[METHOD_NAMES]  # type: ignore[valid-type]  (the registry's names, in its order)

MAX_GAIL_TIMESTEPS = 100_000_000
DEFAULT_GAIL_TIMESTEPS: dict[str, int] = {"cartpole": 80_000, "reacher": 180_000, "lunarlander": 250_000}

DEFAULT_WELCOME = (
    "Thank you for taking part. In this session you will control, or teach a computer to control, "
    "a simple simulated machine with the arrow keys. There are several parts; before each one the "
    "screen explains what your keys do. After each part you answer a few short questions about how "
    "demanding it was. There are no right or wrong answers, and you may take a break or stop at any "
    "time."
)
DEFAULT_THANKS = "That was the last part. Thank you very much for your help! You may close this window now."

_RESERVED = ("source_path", "source_text")  # set by the loader, never by the file (excluded fields)


# --------------------------------------------------------------------------- participant ids


_MAX_RANGE = 10_000  # participants in one group, and in the whole study
MAX_PARTICIPANT_ID = 999_999


def parse_id_ranges(text: str) -> list[int]:
    """``"1-8,12"`` -> [1, ..., 8, 12]; ValueError saying what is wrong.

    Ids are ASCII digits (no other script's digits, no signs or underscores), 1..`MAX_PARTICIPANT_ID`,
    at most `_MAX_RANGE` of them.
    """
    ids: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        m = re.fullmatch(r"([0-9]{1,7})(?:\s*-\s*([0-9]{1,7}))?", part, re.ASCII)
        if not m:
            raise ValueError(f"{part[:20]!r} is not an id or a range; expected ids of ASCII digits, e.g. '1-8,12'")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if lo < 1 or hi < lo or hi > MAX_PARTICIPANT_ID:
            raise ValueError(f"range {part!r} is not allowed; expected ids from 1 to {MAX_PARTICIPANT_ID}, "
                             "low <= high")
        if len(ids) + hi - lo + 1 > _MAX_RANGE:
            raise ValueError(f"{text[:40]!r} names more than {_MAX_RANGE} ids; expected at most {_MAX_RANGE}")
        ids.extend(range(lo, hi + 1))
    return ids


def format_id_ranges(ids: Sequence[int]) -> str:
    """[1, ..., 8, 12] -> ``"1-8,12"`` (sorted, runs collapsed)."""
    out: list[str] = []
    values = sorted(set(ids))
    i = 0
    while i < len(values):
        j = i
        while j + 1 < len(values) and values[j + 1] == values[j] + 1:
            j += 1
        out.append(str(values[i]) if i == j else f"{values[i]}-{values[j]}")
        i = j + 1
    return ",".join(out)


# --------------------------------------------------------------------------- the schema


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class Texts(_Model):
    """What participants read at the start and at the end of their session."""

    welcome: str = Field(DEFAULT_WELCOME, max_length=20_000)
    thanks: str = Field(DEFAULT_THANKS, max_length=20_000)


class Condition(_Model):
    """One condition of the within-subject factor: a method, and what participants are told."""

    id: str = Field(pattern=CONDITION_ID, max_length=40)
    method: MethodName
    space: Literal["state", "action"]
    label: str = Field(min_length=1, max_length=200)
    instructions: str = Field("", max_length=20_000)

    @field_validator("space")
    @classmethod
    def _space_of_method(cls, space: str, info: ValidationInfo) -> str:
        method = info.data.get("method")
        expected = METHODS[method].space if method is not None else space
        if expected != space:
            raise ValueError(f"method {method!r} works in {expected} space, not {space!r}; "
                             f"expected space: {expected}")
        return space


class TaskGroup(_Model):
    """Participants on one task (between-subject), with the task's settings overridden by name.

    ``participants`` is a count (ids assigned consecutively in file order), a string of ids and
    ranges ("1-8,12"; note "8" is participant 8, not eight participants) or a list of ids.
    """

    task: str
    participants: int | str | list[int] = Field(
        description="a count (e.g. 8), ids and ranges in quotes (e.g. '1-8,12') or a list of ids")
    overrides: dict[str, Any] = {}

    @field_validator("task")
    @classmethod
    def _known_task(cls, task: str) -> str:
        if task not in TASKS:
            raise ValueError(unknown("task", task, list(TASKS)))
        return task

    @field_validator("participants", mode="before")
    @classmethod
    def _participants(cls, value: Any) -> Any:
        expected = "a count >= 1 (e.g. 8), ids and ranges in quotes (e.g. '1-8,12') or a list of ids"
        if isinstance(value, bool):
            raise ValueError(f"got {show(value)}; expected {expected}")
        if isinstance(value, int):
            if not 1 <= value <= _MAX_RANGE:
                raise ValueError(f"{show(value)} is out of range; allowed: {expected}, at most {_MAX_RANGE}")
        elif isinstance(value, str):
            ids = parse_id_ranges(value)
            if len(set(ids)) != len(ids):
                raise ValueError(f"{show(value)} lists an id twice; {expected}")
        elif isinstance(value, list):
            if not value or len(value) > _MAX_RANGE or any(
                    isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_PARTICIPANT_ID for v in value):
                raise ValueError(f"{show(value)} is not allowed; expected a list of 1 to {_MAX_RANGE} integer ids "
                                 f"from 1 to {MAX_PARTICIPANT_ID}")
            if len(set(value)) != len(value):
                raise ValueError(f"{show(value)} lists an id twice; ids must be unique")
        else:
            raise ValueError(f"got {show(value)}; expected {expected}")
        return value

    @model_validator(mode="after")
    def _valid_task(self) -> TaskGroup:
        fields = [f.name for f in dataclasses.fields(Task) if f.name != "name"]
        strangers = [(("overrides", k, "[key]"), unknown("task field", k, fields))
                     for k in self.overrides if k not in fields]
        if strangers:
            raise FieldErrors(strangers)
        try:
            build_task(self.task, self.overrides)
        except FieldErrors as exc:
            raise FieldErrors([(("overrides", *loc), msg) for loc, msg in exc.items]) from None
        except ValidationError as exc:
            raise FieldErrors([(("overrides", *loc), msg) for loc, msg, _ in describe_errors(exc, Task)]) from None
        return self

    def explicit_ids(self) -> list[int] | None:
        """The ids this group names, or None when it gives a count."""
        if isinstance(self.participants, int):
            return None
        if isinstance(self.participants, str):
            return parse_id_ranges(self.participants)
        return list(self.participants)

    @property
    def size(self) -> int:
        """How many participants the group has."""
        if isinstance(self.participants, int):
            return self.participants
        return len(self.explicit_ids() or [])


MAX_EPISODES = 1000  # per condition (the paper: 50)


class Episodes(_Model):
    """How many episodes a participant does."""

    max_per_condition: int = Field(50, ge=1, le=MAX_EPISODES)
    evaluation_rollouts: int = Field(10, ge=1, le=1000)  # policy-only rollouts after every learning episode
    practice: int = Field(1, ge=0, le=100)  # action-space teleoperation before the first condition, not analysed


class Tlx(_Model):
    """NASA-TLX: raw10 = the paper's 0..10 integers; tlx100 = 0..100 in steps of 5 (21 points)."""

    scale: Literal["raw10", "tlx100"] = "raw10"
    pairwise: bool = False  # the 15 pairwise comparisons for weights


class Questionnaire(_Model):
    tlx: Tlx = Field(default_factory=Tlx)


class Simulated(_Model):
    """Simulated participants: a profile (`study.teacher_profile`), base teacher parameters and their
    per-participant variation; per task and feedback space when the profile gives them."""

    profile: str = Field(ORACLE, min_length=1, max_length=200)
    teacher: dict[str, Any] = {}
    variation: dict[str, Any] = {}  # field -> [low, high], drawn uniformly per participant
    tlx: dict[str, Any] = {}  # the NASA-TLX response model's settings, validated by study.tlx
    per_task: dict[str, TaskProfile] = {}  # task -> its teachers per space (filled from the profile file)
    calibration: dict[str, Any] = {}  # how the profile was fitted (recorded, not used)

    @model_validator(mode="after")
    def _valid_teacher(self) -> Simulated:
        issues = teacher_issues(self.teacher, self.variation)
        if issues and any(loc[-1] == "[key]" and loc[0] == "teacher" for loc, _ in issues):
            raise FieldErrors(issues)
        issues += settings_issues(TlxModelParams, self.tlx, ("tlx",))
        issues += [(("per_task", *loc), msg) for loc, msg in task_profile_issues(dict(self.per_task))]
        for task, prof in self.per_task.items():
            for space in SPACES:
                mine = getattr(prof, space)
                issues += [(("per_task", task, space, *loc), msg)
                           for loc, msg in teacher_issues(mine.teacher, mine.variation, self.teacher)]
        if self.profile != ORACLE and not self.per_task:
            issues.append((("profile",), f"profile {self.profile!r}: expected {ORACLE!r} or a profile file "
                                         "(e.g. calibrated-2020.yaml, next to the protocol)"))
        if issues:
            raise FieldErrors(issues)
        return self

    def teacher_values(self, task: str | None, space: str | None) -> tuple[dict[str, Any], dict[str, Any]]:
        """(teacher, variation) of ``task`` and ``space``: the profile's over the section's own."""
        prof = self.per_task.get(task) if task is not None else None
        if prof is None or space is None:
            return dict(self.teacher), dict(self.variation)
        mine = getattr(prof, space)
        return {**self.teacher, **mine.teacher}, {**self.variation, **mine.variation}

    def tlx_values(self, task: str | None) -> dict[str, Any]:
        """The NASA-TLX model's settings for ``task``: the profile's task entry over the section's own."""
        prof = self.per_task.get(task) if task is not None else None
        return {**self.tlx, **(prof.tlx if prof is not None else {})}


class Analysis(_Model):
    """Settings of the analysis (BC*, GAIL*, success of a teleoperation episode)."""

    success_threshold: float = Field(0.4, ge=0.0, le=1.0)  # normalised return of a successful episode
    gail_timesteps: dict[str, int] = Field(default_factory=lambda: dict(DEFAULT_GAIL_TIMESTEPS))
    bc_epochs: int = Field(200, ge=1, le=100_000)

    @field_validator("gail_timesteps", mode="before")
    @classmethod
    def _merge_defaults(cls, value: Any) -> Any:
        return {**DEFAULT_GAIL_TIMESTEPS, **value} if isinstance(value, dict) else value

    @model_validator(mode="after")
    def _valid_gail(self) -> Analysis:
        issues = []
        for task, steps in self.gail_timesteps.items():
            if task not in TASKS:
                issues.append((("gail_timesteps", task, "[key]"), unknown("task", task, list(TASKS))))
            elif not 1 <= steps <= MAX_GAIL_TIMESTEPS:
                issues.append((("gail_timesteps", task),
                               f"{show(steps)} is out of range; allowed: an integer in [1, {MAX_GAIL_TIMESTEPS}]"))
        if issues:
            raise FieldErrors(issues)
        return self


MAX_CONDITIONS = 12
MAX_FULL_CONDITIONS = 7  # 'full' counterbalancing runs every order: 7! = 5040


class Protocol(_Model):
    """A validated study protocol. Build it with `load_protocol` or `parse_protocol`."""

    name: str = Field(pattern=SLUG, max_length=64)
    description: str = Field("", max_length=20_000)
    seed: int = Field(ge=0, le=2**63 - 1)
    data_dir: str = Field("", min_length=1, max_length=1000)  # default data/<name>; relative to the cwd
    texts: Texts = Field(default_factory=Texts)
    conditions: list[Condition] = Field(min_length=1, max_length=MAX_CONDITIONS)
    tasks: list[TaskGroup] = Field(min_length=1, max_length=50)
    episodes: Episodes = Field(default_factory=Episodes)
    # recorded: the orders were not planned here; each set's order is the one its data record (imports)
    counterbalancing: Literal["williams", "full", "fixed", "random", "recorded"] = "williams"
    questionnaire: Questionnaire = Field(default_factory=Questionnaire)
    simulated: Simulated = Field(default_factory=Simulated)
    analysis: Analysis = Field(default_factory=Analysis)
    source_path: str | None = Field(None, exclude=True)
    source_text: str = Field("", exclude=True, repr=False)

    @model_validator(mode="before")
    @classmethod
    def _default_data_dir(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("data_dir") is None:
            name = data.get("name")
            data = {**data, "data_dir": f"data/{name}" if isinstance(name, str) and name else "data"}
        return data

    @model_validator(mode="after")
    def _cross_checks(self) -> Protocol:
        issues: list[tuple[tuple[Any, ...], str]] = []
        first: dict[str, int] = {}
        for j, c in enumerate(self.conditions):
            if c.id in first:
                issues.append((("conditions", j, "id"),
                               f"duplicate condition id {c.id!r} (also conditions[{first[c.id]}]); "
                               "expected unique ids"))
            first.setdefault(c.id, j)
        ids, collisions = _resolve_ids(self.tasks)
        issues.extend(collisions)
        if sum(len(g) for g in ids) > _MAX_RANGE:
            issues.append((("tasks",), f"{sum(len(g) for g in ids)} participants in all; expected at most "
                                       f"{_MAX_RANGE}"))
        if self.counterbalancing == "full" and len(self.conditions) > MAX_FULL_CONDITIONS:
            issues.append((("counterbalancing",), f"'full' with {len(self.conditions)} conditions is "
                                                  f"{math.factorial(len(self.conditions))} orders; expected at most "
                                                  f"{MAX_FULL_CONDITIONS} conditions (or williams, random)"))
        issues.extend(self._dead_band_issues())
        if issues:
            raise FieldErrors(issues)
        return self

    def _dead_band_issues(self) -> list[tuple[tuple[Any, ...], str]]:
        band = self.simulated.teacher.get("dead_band")
        if not isinstance(band, list):
            return []
        params = TeacherParams.from_dict(self.simulated.teacher)
        for g in self.tasks:
            task = get_task(g.task, **g.overrides)
            for c in self.conditions:
                space = teacher_space(METHODS[c.method].teacher)
                dims = task.n_features if space == "state" else (1 if task.discrete else task.action_dim)
                try:
                    params.dead_bands(task.name, space, dims)
                except ValueError:
                    return [(("simulated", "teacher", "dead_band"),
                             f"{band!r} has {len(band)} values, but {c.method} on {task.name} needs {dims}; "
                             "expected one number (every dimension) or one value per dimension")]
        return []

    # ---- queries

    def _groups_by_id(self) -> dict[int, list[int]]:
        """Participant -> the indices of their groups, in file order."""
        ids, _ = _resolve_ids(self.tasks)
        out: dict[int, list[int]] = {}
        for i, group in enumerate(ids):
            for p in group:
                out.setdefault(p, []).append(i)
        return out

    def _fail(self, path: str, message: str) -> ProtocolError:
        return ProtocolError([Issue(path, message, self.source_path or f"protocol {self.name!r}")])

    def group_ids(self, group: int) -> list[int]:
        """Sorted participant ids of ``tasks[group]``."""
        return sorted(_resolve_ids(self.tasks)[0][group])

    def participant_ids(self) -> list[int]:
        """Every participant id of the study, sorted."""
        return sorted(self._groups_by_id())

    def select_participants(self, text: str) -> list[int]:
        """``'all'``, or ids and ranges like ``'1-8,12'`` that must all be participants of this protocol."""
        known = self.participant_ids()
        if text.strip() == "all":
            return known
        try:
            ids = parse_id_ranges(text)
        except ValueError as exc:
            raise self._fail("participants", f"{exc}, or 'all'") from None
        strangers = sorted(set(ids) - set(known))
        if strangers:
            raise self._fail("participants", f"{format_id_ranges(strangers)} are not in this protocol; "
                                             f"valid ids: {format_id_ranges(known)}")
        return sorted(set(ids))

    def sets(self) -> list[tuple[int, str]]:
        """Every (participant, task) set of the study: by participant, then in the order of the groups."""
        return [(p, self.tasks[g].task) for p, groups in sorted(self._groups_by_id().items()) for g in groups]

    def tasks_of(self, participant: int) -> list[str]:
        """The tasks a participant does, in the order of the groups; ProtocolError if unknown."""
        return [self.tasks[g].task for g in self._group_indices(participant)]

    def _group_indices(self, participant: int) -> list[int]:
        groups = self._groups_by_id()
        if participant not in groups:
            raise self._fail(f"participant {participant}",
                             f"not in this protocol; valid ids: {format_id_ranges(list(groups))}")
        return groups[participant]

    def group_index(self, participant: int, task: str | None = None) -> int:
        """Index in ``tasks`` of the group of the set (participant, task); ``task`` may be left out for a
        participant with one task. ProtocolError naming the valid ids, or the participant's tasks."""
        indices = self._group_indices(participant)
        if task is None:
            if len(indices) > 1:
                tasks = ", ".join(self.tasks[g].task for g in indices)
                raise self._fail(f"participant {participant}",
                                 f"does several tasks ({tasks}); name the task of the set meant")
            return indices[0]
        for g in indices:
            if self.tasks[g].task == task:
                return g
        tasks = ", ".join(self.tasks[g].task for g in indices)
        raise self._fail(f"participant {participant}", f"does not do task {task!r}; their tasks: {tasks}")

    def group_of(self, participant: int, task: str | None = None) -> TaskGroup:
        """The group of the set (participant, task); see `group_index`."""
        return self.tasks[self.group_index(participant, task)]

    def make_task(self, participant: int, task: str | None = None) -> Task:
        """The set's task with its group's overrides applied; see `group_index`."""
        group = self.group_of(participant, task)
        return get_task(group.task, **group.overrides)

    def condition(self, condition_id: str) -> Condition:
        """The condition with this id; ProtocolError listing the ids if unknown."""
        for c in self.conditions:
            if c.id == condition_id:
                return c
        raise self._fail(f"condition {condition_id!r}", unknown("condition", condition_id,
                                                                   [c.id for c in self.conditions]))

    def teacher_params(self, participant: int, seed: int, task: str | None = None,
                       space: str | None = None) -> TeacherParams:
        """Simulated teacher of ``participant`` in ``task`` and feedback ``space`` (the profile's, over
        ``simulated.teacher``; without a task or space: ``simulated.teacher`` alone), with each
        ``variation`` field drawn uniformly from [low, high] (integers for integer fields) by a stream
        of ``seed`` (the participant's seed) and the field's name. The stream does not depend on the
        task or space, so a person who is slow in one space is slow in the other (each space's range
        is read at the same quantile), and adding a varied field leaves the others as they were.
        """
        self._group_indices(participant)
        return draw_teacher(*self.simulated.teacher_values(task, space), seed, participant)

    def space_teachers(self, participant: int, seed: int, task: str) -> dict[str, TeacherParams]:
        """``teacher_params`` of ``participant`` in ``task`` for each feedback space."""
        return {space: self.teacher_params(participant, seed, task, space) for space in SPACES}

    # ---- identity

    def canonical(self) -> dict[str, Any]:
        """The validated content as a JSON-able dict: defaults filled, participant ids resolved to
        range strings, override and teacher values in their fields' types, no source fields."""
        out = self.model_dump(mode="json")
        ids, _ = _resolve_ids(self.tasks)
        for group, row, group_ids in zip(self.tasks, out["tasks"], ids, strict=True):
            row["participants"] = format_id_ranges(group_ids)
            task = get_task(group.task, **group.overrides)
            row["overrides"] = {k: _jsonable(getattr(task, k)) for k in group.overrides}
        params = TeacherParams.from_dict(self.simulated.teacher)
        out["simulated"]["teacher"] = {k: _jsonable(getattr(params, k)) for k in self.simulated.teacher}
        out["simulated"]["variation"] = _variation_json(self.simulated.variation)
        for task, prof in self.simulated.per_task.items():
            for space in SPACES:
                mine = getattr(prof, space)
                merged = TeacherParams.from_dict({**self.simulated.teacher, **mine.teacher})
                row = out["simulated"]["per_task"][task][space]
                row["teacher"] = {k: _jsonable(getattr(merged, k)) for k in mine.teacher}
                row["variation"] = _variation_json(mine.variation)
        for key in ("per_task", "calibration", "profile"):  # older stores' hashes stay as they were
            if not out["simulated"][key] or (key == "profile" and out["simulated"][key] == ORACLE):
                del out["simulated"][key]
        return out

    def hash(self) -> str:
        """sha256 (hex) of the canonical content: comments, key order and spelling of values do not count."""
        return hashlib.sha256(json.dumps(self.canonical(), sort_keys=True).encode()).hexdigest()


def _variation_json(variation: dict[str, Any]) -> dict[str, list[float | int]]:
    return {k: [int(b) if TEACHER_VARIATION_FIELDS[k] == "int" else float(b) for b in v]
            for k, v in variation.items()}


def _jsonable(value: Any) -> Any:
    if isinstance(value, (tuple, list)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    return value


def _resolve_ids(groups: Sequence[TaskGroup]) -> tuple[list[list[int]], list[tuple[tuple[Any, ...], str]]]:
    """Participant ids per group, and collisions as located issues.

    A count takes the ids after the largest id of the groups before it, in file order. An id may
    appear in groups of different tasks (a person who does several tasks), not twice for one task.
    """
    ids: list[list[int]] = []
    owner: dict[tuple[int, str], int] = {}
    issues = []
    next_id = 1
    for i, g in enumerate(groups):
        mine = g.explicit_ids()
        if mine is None:
            mine = list(range(next_id, next_id + g.size))
        clash = sorted(p for p in mine if (p, g.task) in owner)
        if clash:
            others = sorted({owner[(p, g.task)] for p in clash})
            names = ", ".join(f"tasks[{j}] ({groups[j].task}, ids {format_id_ranges(ids[j])})"
                              for j in others)
            issues.append((("tasks", i, "participants"),
                           f"ids {format_id_ranges(clash)} are also given to {names}; expected each "
                           "participant once per task (a participant may do several different tasks)"))
        for p in mine:
            owner.setdefault((p, g.task), i)
        ids.append(mine)
        next_id = max(next_id, max(mine) + 1)
    return ids, issues


# --------------------------------------------------------------------------- loading

MAX_BYTES = 256 * 1024  # a protocol is a few kilobytes; the paper's is 10
MAX_DEPTH = 24  # nesting of mappings and lists (a protocol needs 5)
MAX_VALUES = 100_000  # values in the document with every YAML alias expanded
MAX_DIGITS = 100  # of an integer


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate a protocol file; ProtocolError with file:line:col on any problem."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        issue = Issue("", f"cannot read the protocol: {exc.strerror or exc}", source)
        raise ProtocolError([issue]) from None
    if len(raw) > MAX_BYTES:
        raise ProtocolError([Issue("", f"the file has {len(raw)} bytes; a protocol has at most {MAX_BYTES}",
                                   source, 1, 1)])
    return _parse(_decode(raw, source), source, source)


def parse_protocol(text: str, source: str = "<string>") -> Protocol:
    """Validate protocol YAML ``text``; ``source`` names it in error messages."""
    return _parse(text, source, None)


def _decode(raw: bytes, source: str) -> str:
    """The file as UTF-8 text (a UTF-8 byte order mark is dropped), or a located error."""
    for bom, name in ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
                      (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16")):
        if raw.startswith(bom):
            raise ProtocolError([Issue("", f"the file is {name} text; save it as UTF-8", source, 1, 1)])
    try:
        return raw.removeprefix(codecs.BOM_UTF8).decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        byte = raw[exc.start]
        raise ProtocolError([Issue("", f"byte 0x{byte:02x} is not UTF-8 text; save the file as UTF-8 (is it "
                                       "a binary file, or saved as latin-1?)", source, line, column)]) from None


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses nesting deeper than `MAX_DEPTH` (its composer recurses)."""

    depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise _TooDeep(mark)
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


class _TooDeep(Exception):
    def __init__(self, mark: Any) -> None:
        self.mark = mark


def _yaml_issue(message: str, source: str, mark: Any) -> ProtocolError:
    line, col = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
    return ProtocolError([Issue("", message, source, line, col)])


def _compose(text: str, source: str) -> tuple[Any, Any]:
    """(the document's root node, the loader that composed it); any YAML problem as a located error."""
    try:
        loader = _Loader(text)
    except yaml.reader.ReaderError as exc:  # a NUL or another character YAML does not allow
        raise _reader_issue(exc, text, source) from None
    try:
        return loader.get_single_node(), loader
    except _TooDeep as exc:
        raise _yaml_issue(f"the document nests deeper than {MAX_DEPTH} levels; a protocol needs about 5",
                          source, exc.mark) from None
    except yaml.reader.ReaderError as exc:
        raise _reader_issue(exc, text, source) from None
    except yaml.MarkedYAMLError as exc:
        raise _syntax_issue(exc, source) from None
    except yaml.YAMLError as exc:
        raise ProtocolError([Issue("", f"YAML error: {exc}", source, 1, 1)]) from None


def _reader_issue(exc: Any, text: str, source: str) -> ProtocolError:
    position = max(0, min(int(exc.position), len(text)))
    line = text.count("\n", 0, position) + 1
    column = position - (text.rfind("\n", 0, position) + 1) + 1
    code = ord(exc.character) if isinstance(exc.character, str) else int(exc.character)
    what = "a NUL byte (is it a binary file?)" if code == 0 else \
        f"the character U+{code:04X}, which YAML does not allow"
    return ProtocolError([Issue("", f"the file contains {what}; expected a text file", source, line, column)])


def _syntax_issue(exc: Any, source: str) -> ProtocolError:
    mark = exc.problem_mark or exc.context_mark
    what = str(exc.problem or exc.context or "cannot read")
    if exc.context and exc.problem and exc.context_mark:
        cm = exc.context_mark
        what += f" ({exc.context} that starts at line {cm.line + 1}, column {cm.column + 1})"
    return _yaml_issue(f"YAML syntax error: {what}", source, mark)


def _check_nodes(root: yaml.Node, source: str) -> None:
    """Refuse what would hang or crash later: aliases that expand beyond `MAX_VALUES` values or nest
    deeper than `MAX_DEPTH` (an alias bomb), aliases that contain themselves, integers beyond `MAX_DIGITS`.

    One pass over the node graph, each distinct node once (sizes and depths memoised), no recursion.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    visiting: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, finished = stack.pop()
        key = id(node)
        children = _children(node)
        if finished:
            visiting.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            if size[key] > MAX_VALUES:
                raise _yaml_issue(f"with its aliases expanded this part has more than {MAX_VALUES} values "
                                  "(an alias bomb?); expected a plain protocol", source, node.start_mark)
            if depth[key] > MAX_DEPTH:
                raise _yaml_issue(f"with its aliases expanded this part nests deeper than {MAX_DEPTH} levels; "
                                  "expected a plain protocol", source, node.start_mark)
            continue
        if key in size:
            continue
        if key in visiting:
            raise _yaml_issue("a YAML alias here refers to a collection that contains it (a recursive "
                              "structure); expected plain values", source, node.start_mark)
        if isinstance(node, yaml.ScalarNode) and node.tag == "tag:yaml.org,2002:int" and \
                sum(ch.isdigit() for ch in node.value) > MAX_DIGITS:
            raise _yaml_issue(f"an integer of more than {MAX_DIGITS} digits; expected a sensible number",
                              source, node.start_mark)
        visiting.add(key)
        stack.append((node, True))
        for child in children:
            if id(child) in visiting:
                raise _yaml_issue("a YAML alias here refers to a collection that contains it (a recursive "
                                  "structure); expected plain values", source, child.start_mark)
            if id(child) not in size:
                stack.append((child, False))


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _construct(loader: Any, root: yaml.Node, source: str) -> Any:
    """The Python value of the document; a scalar that cannot be read (a 13th month) as a located error."""
    try:
        return loader.construct_document(root)
    except yaml.MarkedYAMLError as exc:
        raise _syntax_issue(exc, source) from None
    except (ValueError, TypeError, OverflowError) as exc:
        stack, seen = [root], set()
        while stack:
            node = stack.pop()
            if id(node) in seen:
                continue
            seen.add(id(node))
            if isinstance(node, yaml.ScalarNode):
                try:
                    yaml.SafeLoader("").construct_object(node)
                except Exception as inner:
                    raise _yaml_issue(f"cannot read {node.value[:40]!r} ({node.tag.rsplit(':', 1)[-1]}): "
                                      f"{inner}", source, node.start_mark) from None
            stack.extend(_children(node))
        raise _yaml_issue(f"cannot read the document: {exc}", source, root.start_mark) from None


def _parse(text: str, source: str, path: str | None) -> Protocol:
    if len(text) > MAX_BYTES:
        raise ProtocolError([Issue("", f"the text has {len(text)} characters; a protocol has at most {MAX_BYTES}",
                                   source, 1, 1)])
    root, loader = _compose(text, source)
    try:
        data = None
        if root is not None:
            _check_nodes(root, source)
            dup = list(duplicate_keys(root, source))
            if dup:
                raise ProtocolError(dup)
            data = _construct(loader, root, source)
    finally:
        loader.dispose()

    required = ", ".join(n for n, f in Protocol.model_fields.items() if f.is_required())
    if data is None:
        raise ProtocolError([Issue("", f"the protocol is empty; expected a mapping with at least: {required}",
                                   source, 1, 1)])
    if not isinstance(data, dict):
        line, col = root.start_mark.line + 1, root.start_mark.column + 1
        msg = (f"the top level is {show(data)}; expected a mapping (key: value lines) "
               f"with at least: {required}")
        raise ProtocolError([Issue("", msg, source, line, col)])

    located: list[tuple[tuple[Any, ...], str, str]] = []  # (loc, message, pydantic type)
    for key in _RESERVED:
        if key in data:
            located.append(((key,), unknown("field", key, visible_fields(Protocol)), "extra_forbidden"))
            data = {k: v for k, v in data.items() if k != key}
    try:
        expanded = expand(data, path, source)
    except ProtocolError as exc:  # located at the protocol's `profile:` line, the profile's own place said
        issues = [(("simulated", "profile"), f"{i.source}: " + ": ".join(x for x in (i.path, i.message) if x),
                   "profile") for i in exc.issues]
        raise ProtocolError(place(issues, root, source)) from None
    if expanded is not data:  # the store keeps a text that does not depend on the profile file
        text = (f"# {source} with its simulated participants' profile "
                f"{data['simulated']['profile']} read in\n" + yaml.safe_dump(expanded, sort_keys=False))
        data = expanded
    protocol = None
    try:
        protocol = Protocol.model_validate({**data, "source_path": path, "source_text": text})
    except ValidationError as exc:
        located.extend(describe_errors(exc, Protocol))
    if located:
        raise ProtocolError(place(located, root, source)) from None
    assert protocol is not None
    return protocol


def is_profile_file(path: Path) -> bool:
    """Whether ``path`` holds a simulated participants' profile (its ``tasks`` is a mapping of task
    names; a protocol's is a list of groups)."""
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) if path.stat().st_size <= MAX_BYTES else None
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    return isinstance(data, dict) and isinstance(data.get("tasks"), dict) and "conditions" not in data


def list_protocols(directory: Path = Path("protocols")) -> list[tuple[Path, Protocol | ProtocolError]]:
    """Every ``*.yaml`` / ``*.yml`` file in ``directory`` (sorted), loaded or with its error; [] if
    the directory does not exist. Simulated participants' profile files (`study.teacher_profile`) are
    not protocols and are left out."""
    out: list[tuple[Path, Protocol | ProtocolError]] = []
    if not Path(directory).is_dir():
        return out
    for path in sorted(p for p in Path(directory).iterdir() if p.suffix in (".yaml", ".yml") and p.is_file()):
        if is_profile_file(path):
            continue
        try:
            out.append((path, load_protocol(path)))
        except ProtocolError as exc:
            out.append((path, exc))
    return out


def protocol_diff(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Dotted paths (``tasks[1].overrides.error_constant``) whose values differ between two
    `Protocol.canonical` dicts, including paths added or removed; old's key order, then new keys."""
    out: list[str] = []
    _diff(old, new, "", out)
    return out


def _diff(a: Any, b: Any, path: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in [*a, *(k for k in b if k not in a)]:
            sub = f"{path}.{k}" if path else str(k)
            if k in a and k in b:
                _diff(a[k], b[k], sub, out)
            else:
                out.append(sub)
    elif isinstance(a, list) and isinstance(b, list):
        for i in range(max(len(a), len(b))):
            if i < len(a) and i < len(b):
                _diff(a[i], b[i], f"{path}[{i}]", out)
            else:
                out.append(f"{path}[{i}]")
    elif type(a) is not type(b) or a != b:  # 1 vs 1.0 vs true: the hash tells them apart, so does this
        out.append(path or "(everything)")
