"""`TeacherParams`: every human-like imperfection of a simulated teacher, by name.

A protocol sets these from YAML through `TeacherParams.from_dict`. ``None`` for `dead_band` or
`anticipation` means the task's default (`TASK_DEFAULTS`), which depends on the feedback space.
A pydantic dataclass: every field has its type and finite bounds, and an invalid value raises
pydantic's `ValidationError` (a ValueError) at that field.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, PlainValidator
from pydantic.dataclasses import dataclass

from tips.validation import STRICT, FieldErrors, number_or_numbers, short

# Per task: the state teacher's look-ahead (steps) and dead bands per feedback dimension.
#   cartpole: tip offset in m; reacher: fingertip offset per axis in m;
#   lunarlander: the heuristic's hover_todo / angle_todo (the engines fire at 0.05 / 0.025).
# Action teachers: |a* - a| per dimension in action units (LunarLander: in engine effect, see
# corrective.action_effect; CartPole: the oracle's LQR force in N). Action teleoperation: the
# wanted action's magnitude below which no key is pressed (Reacher: half the teleop step, i.e. the
# nearest of -step, 0, +step; LunarLander: any firing engine is worth a key).
TASK_DEFAULTS: dict[str, dict[str, Any]] = {
    "cartpole": {
        "anticipation": 15.0,
        "state_dead_band": (0.02,),
        "action_dead_band": (0.0,),
        "teleop_dead_band": (0.0,),
    },
    "reacher": {
        "anticipation": 5.0,
        "state_dead_band": (0.02, 0.02),
        "action_dead_band": (0.05, 0.05),
        "teleop_dead_band": (0.1, 0.1),
    },
    "lunarlander": {
        "anticipation": 2.0,
        "state_dead_band": (0.05, 0.025),
        "action_dead_band": (0.1, 0.1),
        "teleop_dead_band": (0.25, 0.25),
    },
    "fishing": {  # flange offsets in m (state): more than half a key press's 5 cm step, so one press from just
        # outside lands inside the band (at 1.5 cm the 0.2 s delay kept the flange oscillating by +-5 cm over the
        # cup and pumping the ball's swing); joint-angle changes in rad (action; teleop: half the step)
        "anticipation": 1.0,
        "state_dead_band": (0.03, 0.04),
        "action_dead_band": (0.02, 0.02, 0.02),
        "teleop_dead_band": (0.025, 0.025, 0.025),
    },
}


DeadBand = Annotated[float | tuple[float, ...] | None,
                     PlainValidator(lambda v: None if v is None else number_or_numbers(v, 0.0, 1000.0, 16))]


@dataclass(frozen=True, config=STRICT)
class TeacherParams:
    """A simulated participant's imperfections; invalid values raise ValueError naming the field."""

    reaction_delay: int = Field(2, ge=0, le=100)
    """Steps between what happens and what the teacher judges: it judges obs[t - reaction_delay]."""
    feedback_probability: float = Field(0.8, gt=0, le=1)
    """P(feedback is given at a step where it is due); 1 - this is the lapse rate."""
    error_probability: float = Field(0.05, ge=0, le=0.5)
    """P(one nonzero sign of a given feedback is flipped), independently per dimension."""
    dead_band: DeadBand = None
    """No correction on a dimension whose error is within this band (one value or one per dim)."""
    anticipation: float | None = Field(None, ge=0, le=1000)
    """Look-ahead in steps: positions are judged at position + anticipation * velocity per step."""
    thinning: float = Field(0.5, ge=0, le=1)
    """Corrective teachers: due rate = max(min_rate, 1 - thinning * clip(last normalised return))."""
    min_rate: float = Field(0.2, gt=0, le=1)
    """Floor of the thinned due rate."""
    patience: int = Field(5, ge=1, le=1000)
    """Stop teaching after this many episodes without an improvement of the best return."""
    min_improvement: float = Field(0.02, ge=0, le=10)
    """An episode improves when its normalised return beats the best so far by more than this."""
    min_episodes: int = Field(10, ge=0, le=1000)
    """Never stop before this many episodes."""
    action_window: int = Field(4, ge=1, le=1000)
    """Action teachers, continuous tasks: the agent's action is judged as the mean of the last this many."""
    hold_still: bool = True
    """Reacher state teachers: press the hold-still key near the target while the arm moves."""
    hold_speed: float = Field(0.05, ge=0, le=100)
    """Fingertip speed (m/s) above which a teacher near the target sees the arm as moving."""
    hold_action: float = Field(0.15, ge=0, le=100)
    """Largest |action| above which a teacher near the target sees the arm as chattering (robot fishing: the
    largest joint-angle change per step the teacher sees, from the observed joint velocities)."""
    action_model: Literal["oracle", "perceived"] = "oracle"
    """Where action-space keys come from. "oracle": the COACH papers' teacher, the expert controller's
    action (`oracles`); "perceived": what a person sees and a mental model of how the keys act, with
    no expert (`perceived`)."""
    dead_band_scale: float = Field(1.0, gt=0, le=100)
    """Multiplies the dead band (the task's default or `dead_band`): how large an error must be to be seen."""
    correction_band_scale: float = Field(1.0, gt=0, le=100)
    """Corrective teachers: multiplies the scaled dead band when the person watches an agent rather than
    steers: how large an error they bother to correct (below 1: they correct what they would leave alone
    while steering; 1: the band they steer by). Teleoperation teachers ignore it."""
    decision_interval: int = Field(1, ge=1, le=100)
    """Steps a judgement lasts: the teacher judges anew every this many steps and holds its key (or
    its silence) in between (intermittent control; 1: judges every step)."""
    press_steps: int = Field(1, ge=1, le=100)
    """Steps a key stays down once pressed (a person's shortest press: at 50 Hz a quick tap is several
    steps): the key decided is held, and counted as feedback, this many steps before the teacher
    judges again. The same in teleoperation (a key held past the moment it was needed: overshoot)
    and in corrections (each correction lasts this long); 1: a press lasts the step it was decided."""
    joint_share: float = Field(0.5, ge=0, le=1)
    """Perceived Reacher keys: a joint's key is pressed when its share of the wanted fingertip motion is
    at least this fraction of the largest joint's."""
    notices_controls: float = Field(1.0, ge=0, le=1)
    """Perceived D-COACH keys: P(a decision takes in what the controls already do, and presses only where
    they do something else); otherwise the person presses the keys the state wants, as in teleoperation
    (one CartPole push lasts 75 ms: the screen shows the cart's motion, not which key the agent chose)."""
    engagement: float = Field(1.0, gt=0, le=1)
    """Corrective teachers: P(a wanted correction is due) in the first episode, before thinning and fatigue."""
    fatigue: float = Field(0.0, ge=0, le=1)
    """Corrective teachers: the due rate shrinks by this fraction with every episode taught."""
    satisfied_return: float = Field(10.0, ge=-10, le=10)
    """Stop once `satisfied_episodes` episodes in a row reach this normalised return (10: never satisfied)."""
    satisfied_episodes: int = Field(1, ge=1, le=1000)
    """Episodes in a row at `satisfied_return` after which the teacher is satisfied and stops."""
    teleop_episodes: int | None = Field(None, ge=1, le=1000)
    """Teleoperation teachers: stop after this many episodes (None: the corrective teachers' stop rule)."""

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TeacherParams:
        """Build from a mapping (e.g. YAML); unknown keys raise `FieldErrors` (a ValueError) naming the allowed."""
        strangers = [k for k in d if k not in cls.fields()]
        if strangers:
            raise FieldErrors([((str(k), "[key]"), f"unknown teacher parameter {short(k)}; "
                                                   f"allowed: {', '.join(cls.fields())}") for k in strangers])
        return cls(**d)

    def dead_bands(self, task: str, space: str, n_dims: int) -> tuple[float, ...]:
        """Dead band per dimension for ``space`` in {"state", "action", "teleop"} on ``task``."""
        band = self.dead_band if self.dead_band is not None else _task_default(task, f"{space}_dead_band")
        if isinstance(band, (int, float)):
            return (float(band),) * n_dims
        if len(band) != n_dims:
            raise ValueError(f"field 'dead_band' = {band!r}: task {task!r} needs one value or {n_dims}")
        return tuple(float(b) for b in band)

    def scaled_dead_bands(self, task: str, space: str, n_dims: int, correcting: bool = False) -> tuple[float, ...]:
        """`dead_bands` times `dead_band_scale` (and `correction_band_scale` where ``correcting``)."""
        scale = self.dead_band_scale * (self.correction_band_scale if correcting else 1.0)
        return tuple(b * scale for b in self.dead_bands(task, space, n_dims))

    def look_ahead(self, task: str) -> float:
        """`anticipation`, or the task's default."""
        return float(self.anticipation if self.anticipation is not None
                     else _task_default(task, "anticipation"))


def _task_default(task: str, key: str) -> Any:
    if task not in TASK_DEFAULTS:
        raise ValueError(f"no teacher defaults for task {task!r}; tasks: {', '.join(TASK_DEFAULTS)}")
    return TASK_DEFAULTS[task][key]
