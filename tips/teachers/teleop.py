"""Teleoperation teachers: a person steering every step, in state space or in action space.

Both keep the human imperfections of `BaseTeacher` (delay, lapses, errors, dead band, the stop
rule) but never thin out: a key is due at every step where there is something to do.
"""

from __future__ import annotations

import numpy as np

from tips.teachers import oracles, perceived
from tips.teachers.corrective import ActionTeacher, StateTeacher


class StateTeleopTeacher(StateTeacher):
    """State-space teleoperation: the state teacher's rule, due every step, never thinned.

    With nothing to correct (inside the dead band, and no hold still) no key is held (None).
    """

    kind = "state_teleop"
    thins = False


class ActionTeleopTeacher(ActionTeacher):
    """Action-space teleoperation: the key a person presses to get the oracle's action.

    Per dimension s = sign(effect(a*)) where |effect(a*)| exceeds the band, else 0 (`action_effect`;
    Reacher's default band is half the teleop step, so s * step is the nearest of -step, 0, +step;
    LunarLander's main engine is off for a* <= 0, so no "up" key then). None when every s is 0.
    CartPole: -1 / +1 for the oracle's action (None if the LQR force is within the band).
    With ``action_model: perceived``: the keys of `perceived.wanted_keys`, judged on what is seen.
    Independent of the agent's action; never thinned.
    """

    kind = "action_teleop"
    space = "teleop"
    thins = False

    def wanted(self, obs: np.ndarray, last_action: int | np.ndarray | None) -> np.ndarray | None:
        if self.params.action_model == "perceived":
            return perceived.wanted_keys(self.task, obs, self.look_ahead, self.seen_band, self.params, teleop=True)
        if self.task.discrete:
            if abs(oracles.cartpole_force(obs)) <= self.dead_band[0]:
                return None
            return np.array([1 if oracles.oracle_action(self.task, obs) == 1 else -1], dtype=np.int8)
        wanted = self.effect(np.asarray(oracles.oracle_action(self.task, obs)))
        h = np.where(np.abs(wanted) > self.dead_band, np.sign(wanted), 0).astype(np.int8)
        return h if h.any() else None
