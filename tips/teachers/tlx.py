"""A simulated participant's NASA-TLX answers: a transparent, seeded response model.

It exists so that simulated studies produce plausible questionnaire data on which the analysis and
the statistics can be tested (a difference planted between conditions must be found; none planted,
none found). It is not evidence about people: a simulated study shows what the model was told.

The model. For subscale j of a participant's condition c, a latent workload in [0, 1]::

    x_j = clip(base_j
               + feedback_weight    * f         [mental, physical, temporal, effort]
               + performance_weight * (1 - r)   [performance, frustration]
               + duration_weight    * d         [physical, effort]
               + space_effect[space] + method_effect[method]     [all six]
               + u                                               [all six, all conditions]
               + e_j,  0, 1)

with f = clip(feedback_rate, 0, 1) (the share of steps with feedback), r = clip(normalised_return,
0, 1), d = episodes / max_episodes, u ~ N(0, participant_sd^2) drawn once per participant (so a
participant's conditions are correlated) and e_j ~ N(0, noise_sd^2) per answer. Performance is
stored as failure (higher = worse, see `study.tlx`), so a poor return raises it. The rating is
x_j on the scale's grid: min + step * round(x_j * (max - min) / step).

Pairwise comparisons: of the pair (a, b) the participant picks a with probability
sigmoid((x_a - x_b) / choice_temperature), i.e. the higher latent workload, with logistic noise.

`space_effect` and `method_effect` are 0 by default: with the defaults the model holds no built-in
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
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

SUBSCALE_IDS: tuple[str, ...] = ("mental", "physical", "temporal", "performance", "effort", "frustration")
SCALES: dict[str, tuple[int, int, int]] = {"raw10": (0, 10, 1), "tlx100": (0, 100, 5)}
"""(min, max, step) per scale name, as in `study.tlx.SCALES`."""
SPACES: tuple[str, ...] = ("state", "action")

FEEDBACK_SUBSCALES: tuple[str, ...] = ("mental", "physical", "temporal", "effort")
PERFORMANCE_SUBSCALES: tuple[str, ...] = ("performance", "frustration")
DURATION_SUBSCALES: tuple[str, ...] = ("physical", "effort")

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


@dataclass(frozen=True)
class TlxModelParams:
    """The response model's parameters (see the module docstring); invalid values raise ValueError."""

    base: float | dict[str, float] = field(default_factory=lambda: dict(DEFAULT_BASE))
    """Per-subscale baseline in [0, 1]: one value for all six, or a dict overriding `DEFAULT_BASE`."""
    feedback_weight: float = 0.40
    """Rise of mental, physical, temporal demand and effort from no feedback to feedback every step."""
    performance_weight: float = 0.45
    """Rise of performance (failure) and frustration from normalised return 1 to 0."""
    duration_weight: float = 0.10
    """Rise of physical demand and effort from no episodes to max_episodes (fatigue)."""
    space_effect: float | dict[str, float] = 0.0
    """Shift of all six per feedback space: a dict {"state": .., "action": ..}, or one value, the
    shift of state-space conditions (action: 0). Default 0: no built-in state/action difference."""
    method_effect: dict[str, float] = field(default_factory=dict)
    """Shift of all six per method name (default none)."""
    participant_sd: float = 0.10
    """SD of the participant's offset, shared by all subscales of all their conditions."""
    noise_sd: float = 0.08
    """SD of each answer's own noise."""
    choice_temperature: float = 0.10
    """Scale of the logistic noise of the pairwise choices (smaller: more by the latent values)."""

    def __post_init__(self) -> None:
        _validate(self)
        for name in ("base", "space_effect", "method_effect"):  # own copies: frozen means frozen
            if isinstance(getattr(self, name), Mapping):
                object.__setattr__(self, name, {k: float(v) for k, v in getattr(self, name).items()})

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TlxModelParams:
        """Build from a mapping (e.g. YAML); unknown keys raise ValueError listing the allowed ones."""
        if not isinstance(d, Mapping):
            raise ValueError(f"NASA-TLX model parameters must be a mapping, not {type(d).__name__}")
        unknown = sorted(str(k) for k in set(d) - set(cls.fields()))
        if unknown:
            raise ValueError(f"unknown NASA-TLX model parameter(s) {', '.join(unknown)}; "
                             f"allowed: {', '.join(cls.fields())}")
        return cls(**d)

    def base_of(self, subscale: str) -> float:
        if isinstance(self.base, Mapping):
            return float(self.base.get(subscale, DEFAULT_BASE[subscale]))
        return float(self.base)

    def space_shift(self, space: str) -> float:
        if isinstance(self.space_effect, Mapping):
            return float(self.space_effect.get(space, 0.0))
        return float(self.space_effect) if space == "state" else 0.0


def _validate(p: TlxModelParams) -> None:
    def bad(name: str, allowed: str) -> ValueError:
        return ValueError(f"NASA-TLX model parameter {name!r} = {getattr(p, name)!r} is not allowed; "
                          f"{allowed}")

    def finite(v: Any) -> bool:
        return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)

    def table(name: str, keys: tuple[str, ...] | None, ok: Any, allowed: str) -> None:
        v = getattr(p, name)
        if isinstance(v, Mapping):
            if keys is not None and not set(v) <= set(keys):
                raise bad(name, f"keys must be among {', '.join(keys)}")
            if not all(isinstance(k, str) for k in v) or not all(finite(x) and ok(x) for x in v.values()):
                raise bad(name, allowed)
        elif not (finite(v) and ok(v)):
            raise bad(name, allowed)

    table("base", SUBSCALE_IDS, lambda x: 0.0 <= x <= 1.0, "each value must be in [0, 1]")
    table("space_effect", SPACES, lambda x: -1.0 <= x <= 1.0, "each value must be in [-1, 1]")
    if not isinstance(p.method_effect, Mapping):
        raise bad("method_effect", "it must be a mapping of method name to a shift in [-1, 1]")
    table("method_effect", None, lambda x: -1.0 <= x <= 1.0, "each value must be in [-1, 1]")
    for name in ("feedback_weight", "performance_weight", "duration_weight"):
        if not (finite(getattr(p, name)) and 0.0 <= getattr(p, name) <= 1.0):
            raise bad(name, "it must be in [0, 1]")
    for name in ("participant_sd", "noise_sd"):
        if not (finite(getattr(p, name)) and 0.0 <= getattr(p, name) <= 1.0):
            raise bad(name, "it must be in [0, 1]")
    if not (finite(p.choice_temperature) and 0.0 < p.choice_temperature <= 10.0):
        raise bad("choice_temperature", "it must be in (0, 10]")


@dataclass
class ConditionExperience:
    """What the participant lived through in one condition, as the response model sees it."""

    method: str
    space: str
    """"state" or "action"."""
    feedback_rate: float
    """Share of steps with feedback (keys per step), over the condition."""
    normalised_return: float
    """The condition's outcome in the task's normalised return range (1: best)."""
    episodes: int
    max_episodes: int

    def __post_init__(self) -> None:
        if not isinstance(self.method, str) or not self.method:
            raise ValueError(f"ConditionExperience.method = {self.method!r}: a method name is needed")
        if self.space not in SPACES:
            raise ValueError(f"ConditionExperience.space = {self.space!r}; spaces: {', '.join(SPACES)}")
        for name in ("feedback_rate", "normalised_return"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"ConditionExperience.{name} = {v!r}: it must be a finite number")
        if self.feedback_rate < 0:
            raise ValueError(f"ConditionExperience.feedback_rate = {self.feedback_rate!r}: it must be >= 0")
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
        shift = p.space_shift(experience.space) + float(p.method_effect.get(experience.method, 0.0))
        return {
            j: p.base_of(j) + shift
            + p.feedback_weight * f * (j in FEEDBACK_SUBSCALES)
            + p.performance_weight * poor * (j in PERFORMANCE_SUBSCALES)
            + p.duration_weight * d * (j in DURATION_SUBSCALES)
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
