"""Action-space keys from what a person sees, with no expert controller behind them.

The "oracle" action teacher of the COACH papers (`oracles`) knows the expert's action: an LQR force,
the torques of an IK + PD controller. Nobody watching the screen knows those. These rules use only
what is visible - positions, their motion (anticipated `look_ahead` steps, as the state teacher
does), what the agent's controls are doing - and a mental model of how each key acts:

- CartPole: "push the cart toward the side the pole tips to" (the cart must get under the pole).
  The same anticipated, centre-biased tip offset as the state teacher judges
  (`corrective.cartpole_state_signs`), with the opposite sign: a tip that should go left means a
  push to the right.
- Reacher: "turn the joints that carry the fingertip toward the target". The person knows the arm's
  geometry (two links turning about the base and the elbow), not its dynamics: the wanted fingertip
  motion d (target minus the anticipated tip) is mapped to joint directions by the transpose of the
  arm's Jacobian, g = J(q)^T d, and a joint's key is pressed when its share |g_j| is at least
  `joint_share` of the largest. Near the target (within the band) while the arm still moves faster
  than `hold_speed`, the person brakes: the keys against the motion of the joints that move most.
- LunarLander: "up fires the main engine, left/right fire the side engines and turn the lander".
  What to do is judged from the visible state with the two intentions of gymnasium's heuristic
  (`oracles.lander_todo`: climb or sink, turn toward an upright, pad-pointing attitude), each term of
  which is a position, a velocity or the tilt the person sees; each intention beyond its band is one
  key. The heuristic's continuous engine commands are not used.

Bands are in what is seen (the task's state-space dead band: metres, or the heuristic's units), since
the person judges the same picture in either space. Teleoperation presses the wanted keys; D-COACH's
corrective teacher presses a key only where the controls visibly do something else
(`corrective_keys`).
"""

from __future__ import annotations

import math

import numpy as np

from tips.tasks import CARTPOLE_HALF_LENGTH, REACHER_LINKS, Task
from tips.teachers import oracles
from tips.teachers.params import TeacherParams

REACHER_DT = 0.02
LANDER_RATE = np.array((0.01, 0.0225, 0.05))


def _cartpole_tip_error(obs: np.ndarray, look_ahead: float) -> float:
    from tips.teachers.corrective import CART_CENTRE_V, CART_CENTRE_X, CARTPOLE_DT  # it imports this module
    x, x_dot, theta, theta_dot = (float(v) for v in obs[:4])
    ahead = look_ahead * CARTPOLE_DT
    x_a = x + ahead * x_dot
    tip_a = x_a + 2 * CARTPOLE_HALF_LENGTH * (math.sin(theta) + ahead * math.cos(theta) * theta_dot)
    return tip_a - (x_a - CART_CENTRE_X * x_a - CART_CENTRE_V * x_dot)


def reacher_jacobian(obs: np.ndarray) -> np.ndarray:
    """d(fingertip)/d(joint angles) of the two-link arm at the observed angles."""
    q0, q1 = oracles.joint_angles(obs)
    l1, l2 = REACHER_LINKS
    s0, s01, c0, c01 = math.sin(q0), math.sin(q0 + q1), math.cos(q0), math.cos(q0 + q1)
    return np.array(((-l1 * s0 - l2 * s01, -l2 * s01), (l1 * c0 + l2 * c01, l2 * c01)))


def _major(values: np.ndarray, share: float) -> np.ndarray:
    """Signs of the entries whose magnitude is at least ``share`` of the largest (none if all are 0)."""
    top = float(np.max(np.abs(values)))
    if top <= 0.0:
        return np.zeros(values.shape, dtype=np.int8)
    return np.where(np.abs(values) >= share * top, np.sign(values), 0).astype(np.int8)


def wanted_keys(task: Task, obs: np.ndarray, look_ahead: float, bands: np.ndarray,
                params: TeacherParams, teleop: bool = False) -> np.ndarray | None:
    """The action-space keys a person would hold for ``obs`` (one sign per action dimension; CartPole:
    one sign, + = push right), or None when nothing is to be done. LunarLander's main engine: +1
    climb, -1 sink (main engine off); in ``teleop`` sinking is no key (no key leaves the engine off)."""
    obs = np.asarray(obs, dtype=np.float64)
    if task.name == "cartpole":
        error = _cartpole_tip_error(obs, look_ahead)
        return None if abs(error) <= bands[0] else np.array([1 if error > 0 else -1], dtype=np.int8)
    if task.name == "reacher":
        tip, vel = oracles.reacher_tip(obs), oracles.reacher_tip_velocity(obs)
        d = oracles.reacher_target(obs) - (tip + look_ahead * REACHER_DT * vel)
        if np.any(np.abs(d) > bands):
            keys = _major(reacher_jacobian(obs).T @ d, params.joint_share)
        elif float(np.linalg.norm(vel)) > params.hold_speed:
            keys = -_major(obs[6:8], params.joint_share)
        else:
            return None
        return keys if keys.any() else None
    if task.name == "lunarlander":
        seen = obs.copy()
        if not (seen[6] or seen[7]):
            seen[[0, 1, 4]] += look_ahead * LANDER_RATE * seen[[2, 3, 5]]
        hover, angle = oracles.lander_todo(seen)
        main = 1 if hover > bands[0] else (-1 if hover < -bands[0] and not teleop else 0)
        keys = np.array([main,
                         0 if abs(angle) <= bands[1] else (-1 if angle > 0 else 1)], dtype=np.int8)
        return keys if keys.any() else None
    raise ValueError(f"no perceived action rule for task {task.name!r}; tasks: cartpole, reacher, lunarlander")


def corrective_keys(task: Task, obs: np.ndarray, wanted: np.ndarray | None, last_action: int | np.ndarray,
                    seen_effect: np.ndarray | None) -> np.ndarray | None:
    """D-COACH: the wanted keys where the controls are visibly not doing that already, or None.

    CartPole: the push, when the cart was last pushed the other way. Reacher: per joint, the wanted
    direction unless that joint already turns that way. LunarLander: per engine, from ``seen_effect``
    (the engines' visible firing, `corrective.action_effect` over the last few steps): fire the main
    engine when wanted and off; cut it when it fires while the lander should sink (``wanted`` 0 on it);
    the wanted side engine unless it fires that way already.
    """
    if task.name == "cartpole":
        if wanted is None:
            return None
        return None if int(last_action) == int(wanted[0] > 0) else wanted
    if task.name == "reacher":
        if wanted is None:
            return None
        qdot = np.asarray(obs, dtype=np.float64)[6:8]
        h = np.where(wanted * np.sign(qdot) > 0, 0, wanted).astype(np.int8)
        return h if h.any() else None
    if task.name == "lunarlander":
        assert seen_effect is not None
        w = wanted if wanted is not None else np.zeros(2, dtype=np.int8)
        main_on, side = seen_effect[0] > 0.0, float(seen_effect[1])
        h0 = 1 if (w[0] > 0 and not main_on) else (-1 if (w[0] < 0 and main_on) else 0)
        h1 = int(w[1]) if w[1] != 0 and np.sign(side) != w[1] else 0
        h = np.array([h0, h1], dtype=np.int8)
        return h if h.any() else None
    raise ValueError(f"no perceived action rule for task {task.name!r}; tasks: cartpole, reacher, lunarlander")
