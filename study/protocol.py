"""The study protocol: a YAML file, validated into a `Protocol` (pydantic v2).

`load_protocol(path)` reads a file; `parse_protocol(text, source)` a string. Every problem is a
`ProtocolError` whose message names the file, line and column (1-based) of the offending key or
value, the field path and what is allowed, e.g.::

    protocols/demo.yaml:12:3: episodes.max_episodes_per_condition: unknown field
    'max_episodes_per_condition'; did you mean 'max_per_condition'? allowed: max_per_condition, ...

The loader composes the YAML into nodes first (as `yaml.compose`: each node keeps its position), then
maps each pydantic error's ``loc`` back to its node. Checks that span fields (a task override, a
teacher parameter, colliding participant ids) raise `_At`, a ValueError that carries the exact
sub-path, so they are located as precisely as plain field errors.

Design: between-subject in task (each `TaskGroup` is a set of participants on one task), within-
subject in condition (every participant does every condition, in a counterbalanced order: see
`study.design`). Relative paths (``data_dir``) are relative to the current working directory of
the process that runs the study, not to the protocol file.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import numpy as np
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

from tips.tasks import TASKS, Task, TaskConfigError, get_task
from tips.teachers import TeacherParams

SLUG = r"^[a-z0-9][a-z0-9-]*$"
CONDITION_ID = r"^[a-z0-9][a-z0-9_-]*$"
_PATTERN_HELP = {
    SLUG: "lowercase letters, digits and '-', starting with a letter or digit (e.g. 'my-study')",
    CONDITION_ID: "lowercase letters, digits, '_' and '-', starting with a letter or digit (e.g. 'tips')",
}

Method = Literal["tips", "dcoach", "teleop_state", "teleop_action"]
METHOD_SPACE: dict[str, str] = {
    "tips": "state", "teleop_state": "state", "dcoach": "action", "teleop_action": "action",
}
# Which per-task dead band a simulated teacher of each method uses (tips.teachers.BaseTeacher.space).
_TEACHER_SPACE = {"tips": "state", "teleop_state": "state", "dcoach": "action", "teleop_action": "teleop"}

DEFAULT_GAIL_TIMESTEPS: dict[str, int] = {"cartpole": 80_000, "reacher": 180_000, "lunarlander": 250_000}

DEFAULT_WELCOME = (
    "Thank you for taking part. In this session you will control, or teach a computer to control, "
    "a simple simulated machine with the arrow keys. There are several parts; before each one the "
    "screen explains what your keys do. After each part you answer a few short questions about how "
    "demanding it was. There are no right or wrong answers, and you may take a break or stop at any "
    "time."
)
DEFAULT_THANKS = "That was the last part. Thank you very much for your help! You may close this window now."

_RESERVED = ("source_path", "source_text")  # set by the loader, never by the file


# --------------------------------------------------------------------------- errors


@dataclass(frozen=True)
class Issue:
    """One problem in a protocol: where it is and what is wrong."""

    path: str
    message: str
    source: str = "<string>"
    line: int | None = None  # 1-based
    column: int | None = None  # 1-based

    def __str__(self) -> str:
        where = self.source + (f":{self.line}:{self.column}" if self.line is not None else "")
        return ": ".join(part for part in (where, self.path, self.message) if part)


class ProtocolError(Exception):
    """An invalid protocol, or a request the protocol cannot answer; one line per `Issue`."""

    def __init__(self, issues: Sequence[Issue] | str) -> None:
        self.issues: list[Issue] = [Issue("", issues, "")] if isinstance(issues, str) else list(issues)
        super().__init__("\n".join(str(i) for i in self.issues))


class _At(ValueError):
    """A validation failure at sub-paths of the model that raises it: [(loc, message), ...]."""

    def __init__(self, items: Sequence[tuple[tuple[Any, ...], str]]) -> None:
        self.items = list(items)
        super().__init__("; ".join(f"{_path(loc)}: {msg}" for loc, msg in self.items))


def _did_you_mean(word: str, allowed: Sequence[str]) -> str:
    close = difflib.get_close_matches(str(word), list(allowed), n=1, cutoff=0.6)
    return f"did you mean {close[0]!r}? " if close else ""


def _unknown(kind: str, word: Any, allowed: Sequence[str]) -> str:
    return f"unknown {kind} {word!r}; {_did_you_mean(str(word), allowed)}allowed: {', '.join(allowed)}"


# --------------------------------------------------------------------------- participant ids


_MAX_RANGE = 10_000


def parse_id_ranges(text: str) -> list[int]:
    """``"1-8,12"`` -> [1, ..., 8, 12]; ValueError saying what is wrong."""
    ids: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if not m:
            raise ValueError(f"{part!r} in {text!r} is not an id or a range; expected e.g. '1-8,12'")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if lo < 1 or hi < lo or hi - lo >= _MAX_RANGE:
            raise ValueError(f"range {part!r} is not allowed; expected ids >= 1, low <= high "
                             f"and at most {_MAX_RANGE} ids in a range")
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

    welcome: str = DEFAULT_WELCOME
    thanks: str = DEFAULT_THANKS


class Condition(_Model):
    """One condition of the within-subject factor: a method, and what participants are told."""

    id: str = Field(pattern=CONDITION_ID)
    method: Method
    space: Literal["state", "action"]
    label: str = Field(min_length=1)
    instructions: str = ""

    @field_validator("space")
    @classmethod
    def _space_of_method(cls, space: str, info: ValidationInfo) -> str:
        method = info.data.get("method")
        if method is not None and METHOD_SPACE[method] != space:
            raise ValueError(f"method {method!r} works in {METHOD_SPACE[method]} space, not {space!r}; "
                             f"expected space: {METHOD_SPACE[method]}")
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
            raise ValueError(_unknown("task", task, list(TASKS)))
        return task

    @field_validator("participants", mode="before")
    @classmethod
    def _participants(cls, value: Any) -> Any:
        expected = "a count >= 1 (e.g. 8), ids and ranges in quotes (e.g. '1-8,12') or a list of ids"
        if isinstance(value, bool):
            raise ValueError(f"got {_show(value)}; expected {expected}")
        if isinstance(value, int):
            if not 1 <= value <= _MAX_RANGE:
                raise ValueError(f"{value} is out of range; allowed: {expected}, at most {_MAX_RANGE}")
        elif isinstance(value, str):
            ids = parse_id_ranges(value)
            if len(set(ids)) != len(ids):
                raise ValueError(f"{value!r} lists an id twice; {expected}")
        elif isinstance(value, list):
            if not value or any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in value):
                raise ValueError(f"{value!r} is not allowed; expected a non-empty list of integer ids >= 1")
            if len(set(value)) != len(value):
                raise ValueError(f"{value!r} lists an id twice; ids must be unique")
        else:
            raise ValueError(f"got {_show(value)}; expected {expected}")
        return value

    @model_validator(mode="after")
    def _valid_task(self) -> TaskGroup:
        fields = [f.name for f in dataclasses.fields(Task) if f.name != "name"]
        unknown = [(("overrides", k, "[key]"), _unknown("task field", k, fields))
                   for k in self.overrides if k not in fields]
        if unknown:
            raise _At(unknown)
        try:
            get_task(self.task, **self.overrides)
        except (ValueError, TypeError) as exc:  # TaskConfigError, or a value the task's checks choke on
            field = _culprit(self.task, self.overrides, exc)
            msg = re.sub(rf"^task '[^']*': (field '{field}'(?: = )?)?", "", str(exc)).removeprefix(": ")
            if not isinstance(exc, TaskConfigError) and field:
                msg = f"{self.overrides[field]!r} is not allowed: {exc}"
            raise _At([(("overrides", field) if field else ("overrides",), msg)]) from None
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


def _culprit(task: str, overrides: dict[str, Any], exc: Exception) -> str | None:
    """The override that ``exc`` is about: the field its message names, else the first one that fails
    alone, else the last one (the combination fails, e.g. a discrete task given a D-COACH error)."""
    m = re.search(r"field '(\w+)'", str(exc))
    if m and m.group(1) in overrides:
        return m.group(1)
    for key, value in overrides.items():
        try:
            get_task(task, **{key: value})
        except (ValueError, TypeError):
            return key
    return list(overrides)[-1] if overrides else None


class Episodes(_Model):
    """How many episodes a participant does."""

    max_per_condition: int = Field(50, ge=1)
    evaluation_rollouts: int = Field(10, ge=1)  # policy-only rollouts after every learning episode
    practice: int = Field(1, ge=0)  # action-space teleoperation before the first condition, not analysed


class Tlx(_Model):
    """NASA-TLX: raw10 = the paper's 0..10 integers; tlx100 = 0..100 in steps of 5 (21 points)."""

    scale: Literal["raw10", "tlx100"] = "raw10"
    pairwise: bool = False  # the 15 pairwise comparisons for weights


class Questionnaire(_Model):
    tlx: Tlx = Field(default_factory=Tlx)


def _teacher_field_kinds() -> dict[str, str]:
    """Numeric TeacherParams fields -> 'int' or 'float' (those a variation may draw)."""
    kinds = {}
    for f in dataclasses.fields(TeacherParams):
        first = str(f.type).split("|")[0].strip()
        if first in ("int", "float"):
            kinds[f.name] = first
    return kinds


TEACHER_VARIATION_FIELDS: dict[str, str] = _teacher_field_kinds()


class Simulated(_Model):
    """Simulated participants: base teacher parameters and their per-participant variation."""

    teacher: dict[str, Any] = {}
    variation: dict[str, Any] = {}  # field -> [low, high], drawn uniformly per participant
    tlx: dict[str, Any] = {}  # the NASA-TLX response model's settings, validated by study.tlx

    @model_validator(mode="after")
    def _valid_teacher(self) -> Simulated:
        fields = list(TeacherParams.fields())
        issues = [(("teacher", k, "[key]"), _unknown("teacher parameter", k, fields))
                  for k in self.teacher if k not in fields]
        if issues:
            raise _At(issues)
        base_ok = True
        try:
            TeacherParams.from_dict(self.teacher)
        except (ValueError, TypeError) as exc:
            base_ok = False
            m = re.search(r"'(\w+)'", str(exc))
            field = m.group(1) if m and m.group(1) in self.teacher else None
            issues.append((("teacher", field) if field else ("teacher",), str(exc)))
        allowed = list(TEACHER_VARIATION_FIELDS)
        for name, bounds in self.variation.items():
            loc = ("variation", name)
            if name not in TEACHER_VARIATION_FIELDS:
                issues.append((loc + ("[key]",), _unknown("numeric teacher parameter", name, allowed)))
                continue
            kind = TEACHER_VARIATION_FIELDS[name]
            numbers = isinstance(bounds, list) and len(bounds) == 2 and all(
                isinstance(b, (int, float)) and not isinstance(b, bool) and math.isfinite(b) for b in bounds)
            if not numbers or (kind == "int" and not all(isinstance(b, int) for b in bounds)):
                issues.append((loc, f"got {_show(bounds)}; expected [low, high] with two "
                                    f"{'integers' if kind == 'int' else 'numbers'}"))
            elif bounds[0] > bounds[1]:
                issues.append((loc, f"{bounds!r} has low > high; expected [low, high] with low <= high"))
            elif base_ok:
                for b in bounds:
                    try:
                        TeacherParams.from_dict({**self.teacher, name: b})
                    except (ValueError, TypeError) as exc:
                        issues.append((loc, f"bound {b!r} is not allowed: {exc}"))
                        break
        if issues:
            raise _At(issues)
        return self


class Analysis(_Model):
    """Settings of the analysis (BC*, GAIL*, success of a teleoperation episode)."""

    success_threshold: float = Field(0.4, ge=0.0, le=1.0)  # normalised return of a successful episode
    gail_timesteps: dict[str, int] = Field(default_factory=lambda: dict(DEFAULT_GAIL_TIMESTEPS))
    bc_epochs: int = Field(200, ge=1)

    @field_validator("gail_timesteps", mode="before")
    @classmethod
    def _merge_defaults(cls, value: Any) -> Any:
        return {**DEFAULT_GAIL_TIMESTEPS, **value} if isinstance(value, dict) else value

    @model_validator(mode="after")
    def _valid_gail(self) -> Analysis:
        issues = []
        for task, steps in self.gail_timesteps.items():
            if task not in TASKS:
                issues.append((("gail_timesteps", task, "[key]"), _unknown("task", task, list(TASKS))))
            elif steps < 1:
                issues.append((("gail_timesteps", task),
                               f"{steps} is out of range; allowed: an integer >= 1"))
        if issues:
            raise _At(issues)
        return self


class Protocol(_Model):
    """A validated study protocol. Build it with `load_protocol` or `parse_protocol`."""

    name: str = Field(pattern=SLUG)
    description: str = ""
    seed: int = Field(ge=0)
    data_dir: str = Field("", min_length=1)  # default data/<name>; relative to the working directory
    texts: Texts = Field(default_factory=Texts)
    conditions: list[Condition] = Field(min_length=1)
    tasks: list[TaskGroup] = Field(min_length=1)
    episodes: Episodes = Field(default_factory=Episodes)
    counterbalancing: Literal["williams", "full", "fixed", "random"] = "williams"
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
        _, collisions = _resolve_ids(self.tasks)
        issues.extend(collisions)
        issues.extend(self._dead_band_issues())
        if issues:
            raise _At(issues)
        return self

    def _dead_band_issues(self) -> list[tuple[tuple[Any, ...], str]]:
        band = self.simulated.teacher.get("dead_band")
        if not isinstance(band, list):
            return []
        params = TeacherParams.from_dict(self.simulated.teacher)
        for g in self.tasks:
            task = get_task(g.task, **g.overrides)
            for c in self.conditions:
                space = _TEACHER_SPACE[c.method]
                dims = task.n_features if space == "state" else (1 if task.discrete else task.action_dim)
                try:
                    params.dead_bands(task.name, space, dims)
                except ValueError:
                    return [(("simulated", "teacher", "dead_band"),
                             f"{band!r} has {len(band)} values, but {c.method} on {task.name} needs {dims}; "
                             "expected one number (every dimension) or one value per dimension")]
        return []

    # ---- queries

    def _groups_by_id(self) -> dict[int, int]:
        ids, _ = _resolve_ids(self.tasks)
        return {p: i for i, group in enumerate(ids) for p in group}

    def _fail(self, path: str, message: str) -> ProtocolError:
        return ProtocolError([Issue(path, message, self.source_path or f"protocol {self.name!r}")])

    def group_ids(self, group: int) -> list[int]:
        """Sorted participant ids of ``tasks[group]``."""
        return sorted(_resolve_ids(self.tasks)[0][group])

    def participant_ids(self) -> list[int]:
        """Every participant id of the study, sorted."""
        return sorted(self._groups_by_id())

    def group_index(self, participant: int) -> int:
        """Index in ``tasks`` of the participant's group; ProtocolError naming the valid ids if unknown."""
        groups = self._groups_by_id()
        if participant not in groups:
            raise self._fail(f"participant {participant}",
                             f"not in this protocol; valid ids: {format_id_ranges(list(groups))}")
        return groups[participant]

    def group_of(self, participant: int) -> TaskGroup:
        """The participant's task group; ProtocolError naming the valid ids if unknown."""
        return self.tasks[self.group_index(participant)]

    def make_task(self, participant: int) -> Task:
        """The participant's task with the group's overrides applied."""
        group = self.group_of(participant)
        return get_task(group.task, **group.overrides)

    def condition(self, condition_id: str) -> Condition:
        """The condition with this id; ProtocolError listing the ids if unknown."""
        for c in self.conditions:
            if c.id == condition_id:
                return c
        raise self._fail(f"condition {condition_id!r}", _unknown("condition", condition_id,
                                                                   [c.id for c in self.conditions]))

    def teacher_params(self, participant: int, seed: int) -> TeacherParams:
        """Simulated teacher of ``participant``: ``simulated.teacher`` with each ``variation`` field
        drawn uniformly from [low, high] (integers for integer fields) by a stream of ``seed`` (the
        participant's seed) and the field's name, so adding a varied field leaves the others as they were.
        """
        self.group_of(participant)
        values = dict(self.simulated.teacher)
        for name, (low, high) in sorted(self.simulated.variation.items()):
            rng = np.random.default_rng(np.random.SeedSequence(
                [seed, participant, stable_hash("teacher-variation"), stable_hash(name)]))
            if TEACHER_VARIATION_FIELDS[name] == "int":
                values[name] = int(rng.integers(low, high, endpoint=True))
            else:
                values[name] = float(rng.uniform(low, high))
        return TeacherParams.from_dict(values)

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
        out["simulated"]["variation"] = {
            k: [int(b) if TEACHER_VARIATION_FIELDS[k] == "int" else float(b) for b in v]
            for k, v in self.simulated.variation.items()
        }
        return out

    def hash(self) -> str:
        """sha256 (hex) of the canonical content: comments, key order and spelling of values do not count."""
        return hashlib.sha256(json.dumps(self.canonical(), sort_keys=True).encode()).hexdigest()


def _jsonable(value: Any) -> Any:
    if isinstance(value, (tuple, list)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    return value


def _resolve_ids(groups: Sequence[TaskGroup]) -> tuple[list[list[int]], list[tuple[tuple[Any, ...], str]]]:
    """Participant ids per group, and collisions as located issues.

    A count takes the ids after the largest id of the groups before it, in file order.
    """
    ids: list[list[int]] = []
    owner: dict[int, int] = {}
    issues = []
    next_id = 1
    for i, g in enumerate(groups):
        mine = g.explicit_ids()
        if mine is None:
            mine = list(range(next_id, next_id + g.size))
        clash = sorted(p for p in mine if p in owner)
        if clash:
            others = sorted({owner[p] for p in clash})
            names = ", ".join(f"tasks[{j}] ({groups[j].task}, ids {format_id_ranges(ids[j])})"
                              for j in others)
            issues.append((("tasks", i, "participants"),
                           f"ids {format_id_ranges(clash)} are also given to {names}; "
                           "expected each participant id in one group only"))
        for p in mine:
            owner.setdefault(p, i)
        ids.append(mine)
        next_id = max(next_id, max(mine) + 1)
    return ids, issues


def stable_hash(text: str) -> int:
    """A 32-bit integer of ``text`` that is the same in every process (unlike ``hash``)."""
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


# --------------------------------------------------------------------------- loading


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate a protocol file; ProtocolError with file:line:col on any problem."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        issue = Issue("", f"cannot read the protocol: {exc.strerror or exc}", str(path))
        raise ProtocolError([issue]) from None
    return _parse(text, str(path), str(path))


def parse_protocol(text: str, source: str = "<string>") -> Protocol:
    """Validate protocol YAML ``text``; ``source`` names it in error messages."""
    return _parse(text, source, None)


def _parse(text: str, source: str, path: str | None) -> Protocol:
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        dup = list(_duplicate_keys(root, source)) if root is not None else []
        if dup:
            raise ProtocolError(dup)
        data = loader.construct_document(root) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = str(exc.problem or exc.context or "cannot read")
        if exc.context and exc.problem and exc.context_mark:
            cm = exc.context_mark
            what += f" ({exc.context} that starts at line {cm.line + 1}, column {cm.column + 1})"
        line, col = (mark.line + 1, mark.column + 1) if mark else (None, None)
        raise ProtocolError([Issue("", f"YAML syntax error: {what}", source, line, col)]) from None
    except yaml.YAMLError as exc:
        raise ProtocolError([Issue("", f"YAML error: {exc}", source)]) from None
    finally:
        loader.dispose()

    required = ", ".join(n for n, f in Protocol.model_fields.items() if f.is_required())
    if data is None:
        raise ProtocolError([Issue("", f"the protocol is empty; expected a mapping with at least: {required}",
                                   source, 1, 1)])
    if not isinstance(data, dict):
        line, col = root.start_mark.line + 1, root.start_mark.column + 1
        msg = (f"the top level is {_show(data)}; expected a mapping (key: value lines) "
               f"with at least: {required}")
        raise ProtocolError([Issue("", msg, source, line, col)])

    located: list[tuple[tuple[Any, ...], str, str]] = []  # (loc, message, pydantic type)
    for key in _RESERVED:
        if key in data:
            located.append(((key,), _unknown("field", key, _fields_of(Protocol)), "extra_forbidden"))
            data = {k: v for k, v in data.items() if k != key}
    protocol = None
    try:
        protocol = Protocol.model_validate({**data, "source_path": path, "source_text": text})
    except ValidationError as exc:
        located.extend(_pydantic_issues(exc))
    if located:
        raise ProtocolError(_place(located, root, source)) from None
    assert protocol is not None
    return protocol


def _duplicate_keys(node: yaml.Node, source: str, loc: tuple[Any, ...] = ()) -> Iterator[Issue]:
    """PyYAML keeps the last of two equal keys silently; a protocol must not."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, yaml.Node] = {}
        for key, value in node.value:
            if isinstance(key, yaml.ScalarNode) and key.tag != "tag:yaml.org,2002:merge":
                if key.value in seen:
                    first, m = seen[key.value].start_mark, key.start_mark
                    yield Issue(_path(loc + (key.value,)),
                                f"duplicate key {key.value!r} (first at line {first.line + 1}); "
                                "expected each key once", source, m.line + 1, m.column + 1)
                seen.setdefault(key.value, key)
            yield from _duplicate_keys(value, source, loc + (getattr(key, "value", "?"),))
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            yield from _duplicate_keys(item, source, loc + (i,))


def list_protocols(directory: Path = Path("protocols")) -> list[tuple[Path, Protocol | ProtocolError]]:
    """Every ``*.yaml`` / ``*.yml`` file in ``directory`` (sorted), loaded or with its error; [] if
    the directory does not exist."""
    out: list[tuple[Path, Protocol | ProtocolError]] = []
    if not Path(directory).is_dir():
        return out
    for path in sorted(p for p in Path(directory).iterdir() if p.suffix in (".yaml", ".yml") and p.is_file()):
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


# --------------------------------------------------------------------------- error messages


def _path(loc: Sequence[Any]) -> str:
    out = ""
    for part in loc:
        if part == "[key]":
            continue
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _show(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list {value!r}" if len(repr(value)) <= 40 else "a list"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"text {value!r}" if len(value) <= 40 else f"text {value[:37]!r}..."
    return repr(value)


def _exponent_hint(value: Any, integer: bool) -> str:
    """PyYAML (YAML 1.1) reads 8e4 as text; say how to write the number."""
    if isinstance(value, str) and re.fullmatch(r"[-+]?\d+(\.\d*)?[eE][-+]?\d+", value.strip()):
        number = float(value)
        written = str(int(number)) if integer and number.is_integer() else repr(number)
        return f" (YAML reads {value!r} as text; write {written})"
    return ""


def _fields_of(model: type[BaseModel]) -> list[str]:
    return [n for n in model.model_fields if n not in _RESERVED]


def _model_of(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) is list:
        return _model_of(get_args(annotation)[0])
    return None


def _field_at(loc: Sequence[Any]) -> Any:
    """The FieldInfo of the last part of ``loc`` if it names a model field (else None)."""
    model: type[BaseModel] | None = Protocol
    info = None
    for part in loc:
        if isinstance(part, int):
            continue
        if model is None or part not in model.model_fields:
            return None
        info = model.model_fields[part]
        model = _model_of(info.annotation)
    return info


def _allowed_range(info: Any, kind: str, ctx: dict[str, Any]) -> str:
    bounds = dict(ctx)
    for m in getattr(info, "metadata", []):
        for name in ("ge", "gt", "le", "lt"):
            if getattr(m, name, None) is not None:
                bounds[name] = getattr(m, name)
    fmt = (lambda x: str(x)) if kind == "an integer" else (lambda x: f"{x:g}")
    lo = ("[", bounds["ge"]) if "ge" in bounds else ("(", bounds["gt"]) if "gt" in bounds else None
    hi = ("]", bounds["le"]) if "le" in bounds else (")", bounds["lt"]) if "lt" in bounds else None
    if lo and hi:
        return f"{kind} in {lo[0]}{fmt(lo[1])}, {fmt(hi[1])}{hi[0]}"
    if lo:
        return f"{kind} {'>=' if lo[0] == '[' else '>'} {fmt(lo[1])}"
    if hi:
        return f"{kind} {'<=' if hi[0] == ']' else '<'} {fmt(hi[1])}"
    return kind


def _expected(info: Any) -> str:
    """What a field takes, in words, for 'missing' messages."""
    if info.description:
        return info.description
    ann = info.annotation
    if get_origin(ann) is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(ann))
    if ann is int:
        return _allowed_range(info, "an integer", {})
    if ann is float:
        return _allowed_range(info, "a number", {})
    if ann is str:
        for m in info.metadata:
            if getattr(m, "pattern", None) in _PATTERN_HELP:
                return "an id of " + _PATTERN_HELP[m.pattern]
        return "text"
    model = _model_of(ann)
    if get_origin(ann) is list:
        if model is None:
            return "a list"
        required = [n for n, f in model.model_fields.items() if f.is_required()]
        return f"a list of mappings, each with {', '.join(required)}"
    return "a mapping" if model else "a value"


def _pydantic_issues(exc: ValidationError) -> Iterator[tuple[tuple[Any, ...], str, str]]:
    for e in exc.errors():
        loc, kind, value, ctx = tuple(e["loc"]), e["type"], e.get("input"), e.get("ctx", {})
        error = ctx.get("error")
        if isinstance(error, _At):
            for sub, msg in error.items:
                yield loc + tuple(sub), msg, kind
            continue
        info = _field_at(loc)
        if kind == "extra_forbidden":
            parent = _field_at(loc[:-1]) if len(loc) > 1 else None
            model = _model_of(parent.annotation) if parent is not None else Protocol
            msg = _unknown("field", loc[-1], _fields_of(model) if model else [])
        elif kind == "missing":
            msg = "missing required field" + (f"; expected {_expected(info)}" if info is not None else "")
        elif kind in ("int_type", "int_parsing", "int_from_float"):
            expected = _allowed_range(info, "an integer", ctx)
            msg = f"got {_show(value)}; expected {expected}{_exponent_hint(value, integer=True)}"
        elif kind in ("float_type", "float_parsing", "finite_number"):
            expected = _allowed_range(info, "a number", ctx)
            msg = f"got {_show(value)}; expected {expected}{_exponent_hint(value, integer=False)}"
        elif kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
            number = "an integer" if info is not None and info.annotation is int else "a number"
            msg = f"{value!r} is out of range; allowed: {_allowed_range(info, number, ctx)}"
        elif kind == "string_type":
            hint = "; put it in quotes" if isinstance(value, (int, float, bool)) else ""
            msg = f"got {_show(value)}; expected text{hint}"
        elif kind in ("bool_type", "bool_parsing"):
            msg = f"got {_show(value)}; expected true or false"
        elif kind == "literal_error":
            options = [str(a) for a in get_args(info.annotation)] if info is not None else []
            msg = (f"{value!r} is not allowed; {_did_you_mean(str(value), options)}"
                   f"allowed: {', '.join(options) or ctx.get('expected')}")
        elif kind == "string_pattern_mismatch":
            pattern = ctx.get("pattern")
            msg = f"{value!r} is not allowed; allowed: {_PATTERN_HELP.get(pattern, pattern)}"
        elif kind == "string_too_short":
            msg = "must not be empty; expected some text"
        elif kind == "too_short":
            n = ctx.get("min_length", 1)
            msg = f"is empty; expected a list of at least {n} item{'s' if n != 1 else ''}"
        elif kind == "list_type":
            msg = f"got {_show(value)}; expected a list ('- item' lines, or [a, b])"
        elif kind in ("dict_type", "model_type", "model_attributes_type"):
            msg = f"got {_show(value)}; expected a mapping ('key: value' lines)"
        elif kind == "invalid_key":
            msg = f"key {_show(value)} is not a field name; expected text keys"
        elif kind == "value_error":
            msg = str(error) if error is not None else e["msg"].removeprefix("Value error, ")
        else:
            msg = e["msg"]
        yield loc, msg, kind


def _place(located: Sequence[tuple[tuple[Any, ...], str, str]], root: yaml.Node, source: str) -> list[Issue]:
    issues = []
    for loc, msg, kind in located:
        node = _node_at(root, loc, key=kind == "extra_forbidden")
        line, col = node.start_mark.line + 1, node.start_mark.column + 1
        issues.append(Issue(_path(loc), msg, source, line, col))
    unique = {(i.line, i.column, i.path, i.message): i for i in issues}
    return sorted(unique.values(), key=lambda i: (i.line or 0, i.column or 0))


def _node_at(root: yaml.Node, loc: Sequence[Any], key: bool) -> yaml.Node:
    """The YAML node of ``loc``: the key node for unknown fields, "[key]" and collections, else the
    value; as deep as the document goes (a missing field points at its parent)."""
    node, key_node = root, None
    for i, part in enumerate(loc):
        if part == "[key]":
            return key_node or node
        last = i == len(loc) - 1
        if isinstance(node, yaml.MappingNode):
            match = next(((k, v) for k, v in node.value
                          if isinstance(k, yaml.ScalarNode) and k.value == str(part)), None)
            if match is None:
                return key_node or node
            key_node, node = match
            if last and key:
                return key_node
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and 0 <= part < len(node.value):
            node, key_node = node.value[part], None
        else:
            return node if isinstance(node, yaml.ScalarNode) or key_node is None else key_node
    block = isinstance(node, (yaml.MappingNode, yaml.SequenceNode)) and not node.flow_style
    if block and key_node is not None:
        return key_node
    return node
