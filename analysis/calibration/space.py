"""The parameters the calibration fits, their search ranges, and how a spread becomes a variation.

Perception and motor parameters (`PERCEPTION`) are first fitted per task and feedback space on the
teleoperation targets alone; from there they are fitted again together with the teaching
parameters (`teaching_params`: how much feedback a person gives over episodes and when they stop),
per task and method, on the teleoperation and the teaching targets. A varied field's range between
people is ``centre * (1 - spread) .. centre * (1 + spread)``, clipped to the search range, with one
relative spread per group of fields: ``spread`` for perception and engagement, ``stop_spread`` for
the stop rule (how long people persist need not vary as much as how they perceive: every 2020
participant taught Reacher to the cap).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Param:
    """One fitted `TeacherParams` field: its search range (log scale for ratios)."""

    name: str
    kind: str  # "int" or "float"
    low: float
    high: float
    log: bool = False

    def suggest(self, trial: Any) -> float | int:
        if self.kind == "int":
            return int(trial.suggest_int(self.name, int(self.low), int(self.high)))
        return float(trial.suggest_float(self.name, self.low, self.high, log=self.log))

    def spread(self, centre: float, spread: float) -> list[float] | list[int]:
        lo = min(max(centre * (1.0 - spread), self.low), self.high)
        hi = min(max(centre * (1.0 + spread), self.low), self.high)
        if self.kind == "int":
            return [int(math.floor(lo + 0.5)), int(math.floor(hi + 0.5))]
        return [float(lo), float(hi)]


PERCEPTION: tuple[Param, ...] = (
    Param("reaction_delay", "int", 0, 10),  # steps: 0-0.8 s
    Param("dead_band_scale", "float", 0.25, 8.0, log=True),
    Param("feedback_probability", "float", 0.2, 1.0),
    Param("error_probability", "float", 0.0, 0.4),
    Param("decision_interval", "int", 1, 10),
    Param("press_steps", "int", 1, 10),  # steps: up to 0.2 s at 50 Hz
)
PERCEPTION_VARIED = ("reaction_delay", "dead_band_scale", "feedback_probability", "error_probability")

def teaching_params(cap: int, method: str, correction_band: bool = False) -> tuple[Param, ...]:
    """The teaching parameters of ``method``; stop counts range up to the people's episode cap. D-COACH's
    also say how often a person takes in what the controls already do (`TeacherParams.notices_controls`).
    With ``correction_band``, also how large an error a person corrects relative to the band they steer by
    (`TeacherParams.correction_band_scale`)."""
    controls = (Param("notices_controls", "float", 0.0, 1.0),) if method == "dcoach" else ()
    band = (CORRECTION_BAND,) if correction_band else ()
    return (
        *controls,
        *band,
        Param("engagement", "float", 0.02, 1.0, log=True),
        Param("fatigue", "float", 0.0, 0.3),
        Param("thinning", "float", 0.0, 1.0),
        Param("min_episodes", "int", 1, cap),
        Param("patience", "int", 1, cap),
        Param("satisfied_return", "float", 0.3, 1.2),  # above 1: never satisfied
        Param("satisfied_episodes", "int", 1, 5),
    )


# A teaching study of a shared dead band moved it x0.4 (CartPole TIPS), x19 (LunarLander TIPS) and x0.6
# (Reacher D-COACH) from where teleoperation had put it, so the range reaches x20 both ways.
CORRECTION_BAND = Param("correction_band_scale", "float", 0.05, 20.0, log=True)
TEACHING_VARIED = ("engagement",)
STOP_VARIED = ("min_episodes", "patience")
SPREAD = Param("spread", "float", 0.0, 0.9)
STOP_SPREAD = Param("stop_spread", "float", 0.0, 0.9)
SPREADS = {p.name: p for p in (SPREAD, STOP_SPREAD)}
TEACHING_NEVER_CONTENT = 10.0  # a satisfied_return no normalised return reaches

# Where every trial of a fresh study starts (the first trial is enqueued): near today's teacher.
PERCEPTION_START = {"reaction_delay": 2, "dead_band_scale": 1.0, "feedback_probability": 0.8,
                    "error_probability": 0.05, "decision_interval": 1, "press_steps": 1,
                    "spread": 0.3}
TEACHING_START = {"correction_band_scale": 1.0, "notices_controls": 1.0, "engagement": 1.0, "fatigue": 0.0,
                  "thinning": 0.5, "min_episodes": 10, "patience": 5, "satisfied_return": 1.2,
                  "satisfied_episodes": 1, "spread": 0.3, "stop_spread": 0.3}


def stop_rule_start(counts: Sequence[float], cap: int) -> dict[str, float]:
    """A second start of a teaching study, its stop rule read off the people's episodes taught: never
    before the fewest any of them taught, and their relative spread as a uniform range's (sqrt(3) sd /
    mean). Empty without counts."""
    if len(counts) == 0:
        return {}
    c = np.asarray(counts, dtype=float)
    fewest = int(min(max(round(c.min()), 1), cap))
    relative = math.sqrt(3) * float(c.std(ddof=1)) / float(c.mean()) if len(c) > 1 and c.mean() > 0 else 0.0
    return {"min_episodes": fewest, "stop_spread": min(max(relative, STOP_SPREAD.low), STOP_SPREAD.high)}


def stop_rule_fixed(counts: Sequence[float], cap: int) -> dict[str, float]:
    """Where every person taught to the cap, the one stop rule that gives what they did: teach to the cap
    (never stop before it, so never give up and never content before it), the same for everyone. Fixed
    rather than searched, since any rule that lets one simulated person stop early misses a target whose
    spread between people is zero. Empty otherwise."""
    if len(counts) == 0 or min(counts) < cap:
        return {}
    return {"min_episodes": cap, "patience": cap, "satisfied_return": TEACHING_NEVER_CONTENT, "satisfied_episodes": 1}


def profile_of(values: dict[str, Any], params: tuple[Param, ...], varied: dict[str, tuple[str, ...]]
               ) -> dict[str, Any]:
    """``{"teacher": ..., "variation": ...}`` from one trial's values; ``varied``: per spread (its name
    among the values) the fields it varies."""
    teacher = {p.name: values[p.name] for p in params}
    by_name = {p.name: p for p in params}
    variation = {name: by_name[name].spread(float(teacher[name]), float(values[spread]))
                 for spread, names in varied.items() for name in names}
    return {"teacher": teacher, "variation": {k: v for k, v in variation.items() if v[0] != v[1]}}
