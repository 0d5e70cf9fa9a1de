"""A simulated participant's NASA-TLX answers: a transparent, seeded response model.

It exists so that simulated studies produce plausible questionnaire data on which the analysis and
the statistics can be tested (a difference planted between conditions must be found; none planted,
none found). It is not evidence about people: a simulated study shows what the model was told.

The model. For subscale j of a participant's condition c, a latent workload in [0, 1]::

    x_j = clip(base_j
               + feedback_weight    * f         [mental, physical, temporal, effort]
               + performance_weight * (1 - r)   [performance, frustration]
               + duration_weight    * d         [physical, effort]
               + error_weight       * q         [mental, performance, frustration]
               + time_weight        * m         [temporal, physical, effort]
               + space_effect[space] + method_effect[method]     [all six]
               + u                                               [all six, all conditions]
               + e_j,  0, 1)

with f = clip(feedback_rate, 0, 1) (the share of steps with feedback), r = clip(normalised_return,
0, 1), d = episodes / max_episodes, q = errors_seen (the share of the condition's episodes that
ended in a visible failure: the pole fell, the lander crashed), m = minutes on the task / 10,
u ~ N(0, participant_sd^2) drawn once per participant (so a participant's conditions are correlated)
and e_j ~ N(0, noise_sd^2) per answer. Performance is stored as failure (higher = worse, see
`study.tlx`), so a poor return raises it. The rating is x_j on the scale's grid:
min + step * round(x_j * (max - min) / step).

Pairwise comparisons: of the pair (a, b) the participant picks a with probability
sigmoid((x_a - x_b) / choice_temperature), i.e. the higher latent workload, with logistic noise.

Every driver is something the participant experienced; `space_effect` and `method_effect` are 0 by
default: with the defaults the model holds no built-in
conclusion about state vs action space or about methods; conditions differ only through what the
participant experienced (feedback rate, return, duration). A difference can be planted explicitly.

Randomness: ``u`` comes from the seed alone; a condition's noise from ``respond(noise_seed=...)``
when given, else from the seed, the method and the space. So the answers do not depend on the order
of calls (a resumed session answers the same; the same condition asked twice answers the same).

This module mirrors the questionnaire's ids and scales (`SUBSCALE_IDS`, `SCALES`) instead of
importing `study.tlx`: `tips` knows nothing of studies. The tests check that the two agree.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Protocol

import numpy as np
import pydantic
from pydantic import Field, PlainValidator
from pydantic_core import PydanticCustomError

from tips.validation import STRICT, FieldErrors, short

SUBSCALE_IDS: tuple[str, ...] = ("mental", "physical", "temporal", "performance", "effort", "frustration")
SCALES: dict[str, tuple[int, int, int]] = {"raw10": (0, 10, 1), "tlx100": (0, 100, 5)}
"""(min, max, step) per scale name, as in `study.tlx.SCALES`."""
SPACES: tuple[str, ...] = ("state", "action")

FEEDBACK_SUBSCALES: tuple[str, ...] = ("mental", "physical", "temporal", "effort")
PERFORMANCE_SUBSCALES: tuple[str, ...] = ("performance", "frustration")
DURATION_SUBSCALES: tuple[str, ...] = ("physical", "effort")
ERROR_SUBSCALES: tuple[str, ...] = ("mental", "performance", "frustration")
TIME_SUBSCALES: tuple[str, ...] = ("temporal", "physical", "effort")
TIME_UNIT_MINUTES = 10.0
"""Minutes on a task that count as 1 for `time_weight`."""

DEFAULT_BASE: dict[str, float] = {
    "mental": 0.35, "physical": 0.30, "temporal": 0.35,
    "performance": 0.10, "effort": 0.35, "frustration": 0.15,
}
"""Latent workload of an effortless, perfectly successful condition: with the default weights the
typical experiences of the study land in the ranges of the thesis' Table 5.1 (demands 0.3..0.8,
1-Performance 0.1..0.45, frustration 0.2..0.7)."""


class _ScaleLike(Protocol):
    min: int
    max: int
    step: int


def _number_or_table(keys: tuple[str, ...] | None, low: float, high: float) -> Any:
    """A validator: one number in [low, high], or a mapping of names (among ``keys``) to such numbers."""
    allowed = f"a number in [{low:g}, {high:g}]"

    def check(value: Any) -> float | dict[str, float]:
        def number(v: Any) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and low <= v <= high

        if keys is not None and number(value):
            return float(value)
        if isinstance(value, Mapping) and len(value) <= 64 and all(isinstance(k, str) for k in value):
            strangers = [k for k in value if keys is not None and k not in keys]
            if strangers:
                raise PydanticCustomError("table_key", "unknown name {name}; allowed: {allowed}",
                                          {"name": short(strangers[0]), "allowed": ", ".join(keys or ())})
            bad = [k for k, v in value.items() if not number(v)]
            if bad:
                raise PydanticCustomError("table_value", "{name}: got {shown}; expected {expected}",
                                          {"name": short(bad[0]), "shown": short(value[bad[0]]), "expected": allowed})
            return {k: float(v) for k, v in value.items()}
        expected = (f"{allowed} or " if keys is not None else "") + f"a mapping of names to {allowed}"
        raise PydanticCustomError("number_or_table", "got {shown}; expected {expected}",
                                  {"shown": short(value), "expected": expected})

    return PlainValidator(check)


@pydantic.dataclasses.dataclass(frozen=True, config=STRICT)
class TlxModelParams:
    """The response model's parameters (see the module docstring); invalid values raise ValueError."""

    base: Annotated[float | dict[str, float], _number_or_table(SUBSCALE_IDS, 0.0, 1.0)] = Field(
        default_factory=lambda: dict(DEFAULT_BASE))
    """Per-subscale baseline in [0, 1]: one value for all six, or a dict overriding `DEFAULT_BASE`."""
    feedback_weight: float = Field(0.40, ge=0, le=1)
    """Rise of mental, physical, temporal demand and effort from no feedback to feedback every step."""
    performance_weight: float = Field(0.45, ge=0, le=1)
    """Rise of performance (failure) and frustration from normalised return 1 to 0."""
    duration_weight: float = Field(0.10, ge=0, le=1)
    """Rise of physical demand and effort from no episodes to max_episodes (fatigue)."""
    error_weight: float = Field(0.0, ge=0, le=1)
    """Rise of mental demand, performance (failure) and frustration from no failed episode to all failed."""
    time_weight: float = Field(0.0, ge=0, le=1)
    """Rise of temporal and physical demand and effort per 10 minutes on the task."""
    space_effect: Annotated[float | dict[str, float], _number_or_table(SPACES, -1.0, 1.0)] = 0.0
    """Shift of all six per feedback space: a dict {"state": .., "action": ..}, or one value, the
    shift of state-space conditions (action: 0). Default 0: no built-in state/action difference."""
    method_effect: Annotated[dict[str, float], _number_or_table(None, -1.0, 1.0)] = Field(default_factory=dict)
    """Shift of all six per method name (default none)."""
    participant_sd: float = Field(0.10, ge=0, le=1)
    """SD of the participant's offset, shared by all subscales of all their conditions."""
    noise_sd: float = Field(0.08, ge=0, le=1)
    """SD of each answer's own noise."""
    choice_temperature: float = Field(0.10, gt=0, le=10)
    """Scale of the logistic noise of the pairwise choices (smaller: more by the latent values)."""

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TlxModelParams:
        """Build from a mapping (e.g. YAML); unknown keys raise `FieldErrors` listing the allowed ones."""
        if not isinstance(d, Mapping):
            raise FieldErrors([((), f"got {short(d)}; expected a mapping of NASA-TLX model parameters")])
        strangers = [k for k in d if k not in cls.fields()]
        if strangers:
            raise FieldErrors([((str(k), "[key]"), f"unknown NASA-TLX model parameter {short(k)}; "
                                                   f"allowed: {', '.join(cls.fields())}") for k in strangers])
        return cls(**d)

    def base_of(self, subscale: str) -> float:
        if isinstance(self.base, Mapping):
            return float(self.base.get(subscale, DEFAULT_BASE[subscale]))
        return float(self.base)

    def space_shift(self, space: str) -> float:
        if isinstance(self.space_effect, Mapping):
            return float(self.space_effect.get(space, 0.0))
        return float(self.space_effect) if space == "state" else 0.0


@dataclass
class ConditionExperience:
    """What the participant lived through in one condition, as the response model sees it."""

    method: str
    space: str
    """"state" or "action"."""
    feedback_rate: float
    """Share of steps with feedback (keys per step), over the condition."""
    normalised_return: float
    """The returns the participant saw: the mean normalised return of the condition's episodes (1: best)."""
    episodes: int
    max_episodes: int
    errors_seen: float = 0.0
    """Share of the condition's episodes that ended in a visible failure (terminated before the time limit)."""
    minutes: float = 0.0
    """Time on the task in this condition (steps times the task's step duration), in minutes."""

    def __post_init__(self) -> None:
        if not isinstance(self.method, str) or not self.method:
            raise ValueError(f"ConditionExperience.method = {self.method!r}: a method name is needed")
        if self.space not in SPACES:
            raise ValueError(f"ConditionExperience.space = {self.space!r}; spaces: {', '.join(SPACES)}")
        for name in ("feedback_rate", "normalised_return", "errors_seen", "minutes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"ConditionExperience.{name} = {v!r}: it must be a finite number")
        for name in ("feedback_rate", "minutes"):
            if getattr(self, name) < 0:
                raise ValueError(f"ConditionExperience.{name} = {getattr(self, name)!r}: it must be >= 0")
        if not 0.0 <= self.errors_seen <= 1.0:
            raise ValueError(f"ConditionExperience.errors_seen = {self.errors_seen!r}: it must be in [0, 1]")
        for name in ("episodes", "max_episodes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise ValueError(f"ConditionExperience.{name} = {v!r}: it must be an integer")
        if not 0 <= self.episodes <= self.max_episodes or self.max_episodes < 1:
            raise ValueError(f"ConditionExperience: episodes = {self.episodes}, max_episodes = "
                             f"{self.max_episodes}; need 0 <= episodes <= max_episodes, max_episodes >= 1")


def _crc(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


class TlxResponder:
    """One simulated participant answering the NASA-TLX after each condition (see the module docstring)."""

    def __init__(self, params: TlxModelParams | None = None, seed: int | np.random.SeedSequence = 0) -> None:
        self.params = params if params is not None else TlxModelParams()
        root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self._entropy, self._spawn_key = root.entropy, tuple(root.spawn_key)
        rng = np.random.default_rng(self._child(0))
        self.participant_offset: float = float(rng.normal(0.0, self.params.participant_sd))

    def _child(self, *key: int) -> np.random.SeedSequence:
        return np.random.SeedSequence(self._entropy, spawn_key=self._spawn_key + key)

    def expected(self, experience: ConditionExperience) -> dict[str, float]:
        """The latent workload per subscale before the participant offset, noise and clipping."""
        p = self.params
        f = min(max(float(experience.feedback_rate), 0.0), 1.0)
        poor = 1.0 - min(max(float(experience.normalised_return), 0.0), 1.0)
        d = experience.episodes / experience.max_episodes
        q = float(experience.errors_seen)
        m = float(experience.minutes) / TIME_UNIT_MINUTES
        shift = p.space_shift(experience.space) + float(p.method_effect.get(experience.method, 0.0))
        return {
            j: p.base_of(j) + shift
            + p.feedback_weight * f * (j in FEEDBACK_SUBSCALES)
            + p.performance_weight * poor * (j in PERFORMANCE_SUBSCALES)
            + p.duration_weight * d * (j in DURATION_SUBSCALES)
            + p.error_weight * q * (j in ERROR_SUBSCALES)
            + p.time_weight * m * (j in TIME_SUBSCALES)
            for j in SUBSCALE_IDS
        }

    def respond(self, experience: ConditionExperience, scale: str | _ScaleLike = "raw10",
                pairwise: bool = False, noise_seed: int | None = None) -> dict[str, Any]:
        """Answers ``{"ratings": {id: int}, "weights_choices": {"a|b": id} or None}`` for `study.tlx`.

        The answer noise comes from ``noise_seed`` when given (e.g. derived from the condition's id),
        else from the responder's seed, the method and the space.
        """
        lo, hi, step = _scale(scale)
        if noise_seed is not None:
            if isinstance(noise_seed, bool) or not isinstance(noise_seed, (int, np.integer)) \
                    or noise_seed < 0:
                raise ValueError(f"noise_seed = {noise_seed!r}: it must be an integer >= 0 or None")
            rng = np.random.default_rng(np.random.SeedSequence(int(noise_seed)))
        else:
            rng = np.random.default_rng(self._child(1, _crc(experience.method), _crc(experience.space)))
        noise = rng.normal(0.0, self.params.noise_sd, len(SUBSCALE_IDS))
        mean = self.expected(experience)
        latent = {j: min(max(mean[j] + self.participant_offset + e, 0.0), 1.0)
                  for j, e in zip(SUBSCALE_IDS, noise, strict=True)}
        ratings = {j: lo + step * int(round(x * (hi - lo) / step)) for j, x in latent.items()}
        choices: dict[str, str] | None = None
        if pairwise:
            pairs = list(itertools.combinations(SUBSCALE_IDS, 2))
            u = rng.random(len(pairs))
            t = self.params.choice_temperature
            choices = {}
            for (a, b), ui in zip(pairs, u, strict=True):
                p_a = 1.0 / (1.0 + math.exp(-(latent[a] - latent[b]) / t))
                choices[f"{a}|{b}"] = a if ui < p_a else b
        return {"ratings": ratings, "weights_choices": choices}


def _scale(scale: str | _ScaleLike) -> tuple[int, int, int]:
    if isinstance(scale, str):
        if scale not in SCALES:
            raise ValueError(f"unknown NASA-TLX scale {scale!r}; scales: {', '.join(SCALES)}")
        return SCALES[scale]
    try:
        lo, hi, step = int(scale.min), int(scale.max), int(scale.step)
    except (AttributeError, TypeError, ValueError):
        raise ValueError(f"not a NASA-TLX scale: {scale!r}; scales: {', '.join(SCALES)}") from None
    if step < 1 or hi <= lo or (hi - lo) % step:
        raise ValueError(f"not a NASA-TLX scale: min {lo}, max {hi}, step {step}")
    return lo, hi, step
