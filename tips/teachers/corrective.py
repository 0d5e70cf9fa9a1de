"""Corrective teachers: state space (for TIPS) and action space (for D-COACH).

The per-task rules are plain functions so the teleoperation teachers can reuse them. Every rule
judges one observation (the delayed one); ``look_ahead`` is in steps, ``bands`` per dimension.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from tips.feedback import Feedback
from tips.tasks import CARTPOLE_HALF_LENGTH, Task
from tips.teachers import oracles, perceived
from tips.teachers.base import BaseTeacher
from tips.teachers.fishing import fishing_state_signs
from tips.teachers.params import TeacherParams

# CartPole: a person keeps the tip above a point a little toward the centre from the cart, so
# the cart drifts back: tip_target = x_a - CART_CENTRE_X * x_a - CART_CENTRE_V * xdot, x_a the
# anticipated cart position (gains: the LQR's, relative to its angle gain).
CART_CENTRE_X, CART_CENTRE_V = 0.03, 0.06
CARTPOLE_DT = 0.02
REACHER_DT = 0.02
# LunarLander: position change per step in obs units = velocity obs * these (x, y, angle)
LANDER_RATE = np.array((0.01, 0.0225, 0.05))


def _signs(error: np.ndarray, bands: np.ndarray) -> np.ndarray:
    return np.where(np.abs(error) > bands, np.sign(error), 0).astype(np.int8)


def cartpole_state_signs(obs: np.ndarray, look_ahead: float, bands: np.ndarray) -> np.ndarray | None:
    """Move the pole tip toward the centre-biased point over the cart; both anticipated.

    Positions are extrapolated ``look_ahead`` steps with their velocities; h = sign(tip_target -
    tip) outside the band, else None (CartPole has no hold key). Pushing right moves the tip left
    within one step, so "tip left" when the pole leans right is what balances.
    """
    x, x_dot, theta, theta_dot = (float(v) for v in obs[:4])
    ahead = look_ahead * CARTPOLE_DT
    x_a = x + ahead * x_dot
    tip_a = x_a + 2 * CARTPOLE_HALF_LENGTH * (math.sin(theta) + ahead * math.cos(theta) * theta_dot)
    target = x_a - CART_CENTRE_X * x_a - CART_CENTRE_V * x_dot
    h = _signs(np.array([target - tip_a]), bands)
    return h if h.any() else None


def reacher_state_signs(
    obs: np.ndarray, last_action: np.ndarray | None, look_ahead: float, bands: np.ndarray,
    params: TeacherParams, hold_key: bool,
) -> np.ndarray | None:
    """Per axis: move the (anticipated) fingertip toward the target, outside the band.

    Within the band on both axes, while the tip moves faster than `hold_speed` or the last action
    exceeds `hold_action` (chatter the eye sees as shaking), press hold still (all zeros);
    otherwise there is nothing to say (None).
    """
    tip, vel = oracles.reacher_tip(obs), oracles.reacher_tip_velocity(obs)
    h = _signs(oracles.reacher_target(obs) - (tip + look_ahead * REACHER_DT * vel), bands)
    if h.any():
        return h
    if not (hold_key and params.hold_still):
        return None
    chatter = last_action is not None and float(np.max(np.abs(last_action))) > params.hold_action
    return h if chatter or float(np.linalg.norm(vel)) > params.hold_speed else None


def lander_state_signs(obs: np.ndarray, look_ahead: float, bands: np.ndarray) -> np.ndarray | None:
    """(up/down, rotate) = signs of the heuristic's (hover_todo, angle_todo), outside the bands.

    The teacher judges the position extrapolated ``look_ahead`` steps; both keys may be given.
    """
    seen = np.array(obs, dtype=np.float64)
    if not (seen[6] or seen[7]):
        seen[[0, 1, 4]] += look_ahead * LANDER_RATE * seen[[2, 3, 5]]
    h = _signs(np.array(oracles.lander_todo(seen)), bands)
    return h if h.any() else None


def state_signs(
    task: Task, obs: np.ndarray, last_action: int | np.ndarray | None, look_ahead: float,
    bands: np.ndarray, params: TeacherParams,
) -> np.ndarray | None:
    """The state-space correction for ``task`` (one sign per feedback feature), or None."""
    if task.name == "cartpole":
        return cartpole_state_signs(obs, look_ahead, bands)
    if task.name == "reacher":
        action = None if last_action is None else np.asarray(last_action, dtype=np.float64)
        return reacher_state_signs(obs, action, look_ahead, bands, params, task.hold_key is not None)
    if task.name == "lunarlander":
        return lander_state_signs(obs, look_ahead, bands)
    if task.name == "fishing":
        return fishing_state_signs(obs, look_ahead, bands, params.hold_speed, params.hold_action,
                                   params.hold_still and task.hold_key is not None)
    raise ValueError(f"no state teacher for task {task.name!r}; tasks: cartpole, reacher, lunarlander, fishing")


def action_effect(task: Task, action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """What a person sees of a continuous action: the action within its bounds, or, for
    LunarLander, the engines: main off for a0 <= 0, else power (min(a0, 1) + 1) / 2; side
    engines off for |a1| <= 0.5, else signed power min(|a1|, 1).
    """
    a = np.clip(np.asarray(action, dtype=np.float64), low, high)
    if task.name == "lunarlander":
        main = 0.0 if a[0] <= 0 else (a[0] + 1.0) / 2.0
        side = 0.0 if abs(a[1]) <= 0.5 else a[1]
        return np.array((main, side))
    return a


class StateTeacher(BaseTeacher):
    """Corrective teacher in state space (TIPS): which way each feedback feature should move.

    Rule per task: `cartpole_state_signs`, `reacher_state_signs`, `lander_state_signs`, on the
    observation `reaction_delay` steps ago; then thinning, lapses and errors (`BaseTeacher`).
    """

    kind = "state"
    space = "state"
    thins = True

    def wanted(self, obs: np.ndarray, last_action: int | np.ndarray | None) -> np.ndarray | None:
        return state_signs(self.task, obs, last_action, self.look_ahead, self.dead_band, self.params)


class ActionTeacher(BaseTeacher):
    """Corrective teacher in action space (D-COACH): the COACH papers' teacher plus delay, or, with
    ``action_model: perceived``, a person's judgement of what is seen (`perceived`).

    Perceived: the wanted keys of `perceived.wanted_keys` (bands: the task's state-space dead band,
    in what is seen), given where the controls visibly do something else (`perceived.corrective_keys`),
    or, at a decision that does not take the controls in (1 - ``notices_controls``), given as they are.
    Oracle:
    a* = oracle action for the delayed observation. Continuous: h = sign(effect(a*) -
    effect(a_seen)) per dimension outside the band (`action_effect`), where a_seen is the mean of
    the last `action_window` executed actions: a person cannot see one 50 ms torque step, and a
    teacher that compares with the last action alone chases its own corrections (the executed
    label a + h e), which made D-COACH on Reacher chatter at full torque. CartPole: the oracle's
    action (-1 left, +1 right) when the last action differs from it and the LQR force exceeds
    the band, else None. No feedback at an episode's first step (no last action).
    """

    kind = "action"
    space = "action"
    thins = True

    def __init__(self, task: Task, params: TeacherParams, seed: int) -> None:
        super().__init__(task, params, seed)
        self._bounds = None if task.discrete else task.action_bounds()
        self._actions: deque[np.ndarray] = deque(maxlen=params.action_window)
        seen = params.scaled_dead_bands(task.name, "state", task.n_features, correcting=self.thins)
        self.seen_band = np.asarray(seen, dtype=np.float64)

    def effect(self, action: np.ndarray) -> np.ndarray:
        assert self._bounds is not None
        return action_effect(self.task, action, *self._bounds)

    def reset(self) -> None:
        super().reset()
        self._actions.clear()

    def feedback(self, obs: np.ndarray, last_action: int | np.ndarray | None) -> Feedback:
        if last_action is not None and not self.task.discrete:
            self._actions.append(self.effect(np.asarray(last_action)))
        return super().feedback(obs, last_action)

    def wanted(self, obs: np.ndarray, last_action: int | np.ndarray | None) -> np.ndarray | None:
        if last_action is None:
            return None
        if self.params.action_model == "perceived":
            keys = perceived.wanted_keys(self.task, obs, self.look_ahead, self.seen_band, self.params)
            noticed = self.params.notices_controls
            if keys is not None and noticed < 1.0 and self.rng.random() >= noticed:
                return keys  # judged on the state alone, not on what the controls already do
            seen = None if self.task.discrete else np.mean(self._actions, axis=0)
            return perceived.corrective_keys(self.task, obs, keys, last_action, seen)
        if self.task.discrete:
            if abs(oracles.cartpole_force(obs)) <= self.dead_band[0]:
                return None
            best = oracles.oracle_action(self.task, obs)
            return None if int(last_action) == best else np.array([1 if best == 1 else -1], dtype=np.int8)
        best = np.asarray(oracles.oracle_action(self.task, obs))
        h = _signs(self.effect(best) - np.mean(self._actions, axis=0), self.dead_band)
        return h if h.any() else None
