"""The simulated person at the fishing task: what they want the end effector to do, and the oracle.

A person sees the arm, the ball and the cup, and follows the strategy the paper's demonstrator used
(section 5.3): carry the ball above the cup high enough to clear the rim, wait (holding the arm still)
until the swinging ball is over the cup's opening, bring the end effector down at that moment so
that the ball drops in, lift it out again if it catches beside the cup, and keep the arm still
while the ball lies in the cup. `fishing_state_signs` says this per step as
signs on the end effector's (x, z), judged on positions anticipated ``look_ahead`` steps ahead;
`fishing_action` is the same intent as joint-angle changes (the action-space oracle, for D-COACH and
action teleoperation), through the arm's Jacobian.
"""

from __future__ import annotations

import numpy as np

from tips.envs.fishing import (
    ACTION_LIMIT,
    CONTROL_DT,
    JOINT_LIMITS,
    MIN_EE_HEIGHT,
    SEGMENTS,
    end_effector,
    end_effector_velocity,
    scene,
)

RIM_CLEARANCE = 0.04  # m: the ball's bottom stays this far above the rim while it is carried
REST_SLACK = 0.04  # m: with the ball in the cup the flange sits this far below a taut thread's height
OPENING_MARGIN = 0.006  # m: the ball counts as over the opening this far inside the walls
NEAR_CUP = 0.1  # m: a low ball this close to the cup's side is lifted before the arm moves sideways
ORACLE_STEP = 0.03  # m: the oracle's end-effector move per sign and step
ORACLE_DAMPING = 0.05  # damped least squares


def heights() -> tuple[float, float]:
    """(carry height, rest height) of the end effector: over the rim with clearance; ball in the cup, slack."""
    s = scene()
    carry = s.cup_rim + RIM_CLEARANCE + s.ball_radius + s.thread_length
    rest = max(MIN_EE_HEIGHT + 0.01, s.cup_bottom + s.ball_radius + s.thread_length - REST_SLACK)
    return carry, rest


def _signs(error: np.ndarray, bands: np.ndarray) -> np.ndarray:
    return np.where(np.abs(error) > bands, np.sign(error), 0).astype(np.int8)


def fishing_wanted(obs: np.ndarray, look_ahead: float, bands: np.ndarray) -> tuple[np.ndarray, str]:
    """Signs for the end effector's (x, z) (zeros: keep still), and the phase of the strategy.

    Positions are extrapolated ``look_ahead`` steps with their velocities. Phases, in order: "rest"
    (the ball lies in the cup: keep the flange over the cup at the rest height); "lower" (the ball
    below the rim and over the opening, the flange over the cup: go on down); "lift" (a low ball
    beside the cup); "carry" (the flange not yet over the cup at the carry height); over the cup:
    "wait" (keep still) while the swinging ball is not over the opening, "lower" when it is (the
    moment to bring the end effector down).
    """
    s = scene()
    obs = np.asarray(obs, dtype=np.float64)
    ahead = look_ahead * CONTROL_DT
    ee = end_effector(obs[0:3]) + ahead * end_effector_velocity(obs[0:3], obs[3:6])
    ball = obs[6:8] + ahead * obs[8:10]
    carry, rest = heights()
    down = np.array((0, -1 if ee[1] > rest + bands[1] else 0), dtype=np.int8)
    if s.ball_in_cup(obs[6:8]):
        h = _signs(np.array((s.cup_x - ee[0], rest - ee[1])), bands)
        h[1] = min(h[1], 0)  # never pull up on a ball that lies in the cup
        return h, "rest"
    over_opening = abs(ball[0] - s.cup_x) < s.cup_half_width - s.ball_radius - OPENING_MARGIN
    ee_over = abs(ee[0] - s.cup_x) <= bands[0]
    low = obs[7] - s.ball_radius < s.cup_rim + 0.5 * RIM_CLEARANCE
    if low and over_opening and ee_over:
        return down, "lower"
    if low and abs(obs[6] - s.cup_x) < s.cup_half_width + NEAR_CUP:
        return np.array((0, 1), dtype=np.int8), "lift"
    h = _signs(np.array((s.cup_x - ee[0], carry - ee[1])), bands)
    if h.any():
        return h, "carry"
    return (down, "lower") if over_opening else (h, "wait")


def fishing_state_signs(obs: np.ndarray, look_ahead: float, bands: np.ndarray, hold_speed: float,
                        hold_action: float, hold_key: bool) -> np.ndarray | None:
    """The state-space correction (signs on end-effector x, z), zeros for "hold still", or None.

    With the hold key, hold still where the person wants the arm still (waiting over the cup, or
    the ball in the cup) while it visibly moves: the flange faster than ``hold_speed`` m/s, or a
    joint turning more than ``hold_action`` rad per step. What is judged is the motion the person
    sees, not the command: at the height limit a large command moves nothing, and a person would not
    press a key against an arm that stands still (judging the command kept the hold key down at the
    limit for the rest of the round).
    """
    h, _ = fishing_wanted(obs, look_ahead, bands)
    if h.any():
        return h
    if not hold_key:
        return None
    obs = np.asarray(obs, dtype=np.float64)
    moving = float(np.linalg.norm(end_effector_velocity(obs[0:3], obs[3:6]))) > hold_speed
    turning = float(np.max(np.abs(obs[3:6]))) * CONTROL_DT > hold_action
    return h if moving or turning else None


def jacobian(q: np.ndarray) -> np.ndarray:
    """d(x, z)/dq of the flange (2 x 3)."""
    a = np.cumsum(np.asarray(q, dtype=np.float64))
    jac = np.zeros((2, 3))
    for i, length in enumerate(SEGMENTS):
        for j in range(i + 1):
            jac[0, j] += length * np.cos(a[i])
            jac[1, j] -= length * np.sin(a[i])
    return jac


def fishing_action(obs: np.ndarray, look_ahead: float = 0.0, bands: np.ndarray | None = None) -> np.ndarray:
    """Joint-angle changes that move the flange ``ORACLE_STEP`` per wanted sign (zeros: stay).

    Damped least squares on the flange Jacobian, with the null space pulling the joints toward the
    middle of their range; clipped to the action bounds.
    """
    bands = np.full(2, 0.02) if bands is None else bands
    h, _ = fishing_wanted(obs, look_ahead, bands)
    q = np.asarray(obs, dtype=np.float64)[0:3]
    if not h.any():
        return np.zeros(3, dtype=np.float32)
    jac = jacobian(q)
    inverse = jac.T @ np.linalg.inv(jac @ jac.T + ORACLE_DAMPING**2 * np.eye(2))
    middle = 0.5 * (JOINT_LIMITS[0] + JOINT_LIMITS[1])
    null = (np.eye(3) - inverse @ jac) @ (0.2 * (middle - q))
    dq = inverse @ (ORACLE_STEP * h.astype(np.float64)) + null
    return np.clip(dq, -ACTION_LIMIT, ACTION_LIMIT).astype(np.float32)
