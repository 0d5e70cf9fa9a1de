"""One expert controller per task: the simulated teacher's intent, never shown to the agent.

`oracle_action(task, obs)` is what a skilled person would do. The teachers in this package turn
it (or the same intent in state space) into imperfect, human-like key presses.

- CartPole: discrete LQR on the linearised semi-implicit-Euler dynamics; push toward the sign of
  the LQR force (`cartpole_force`).
- Reacher: inverse kinematics to the target's joint angles, then a joint-space PD law on the
  torque with the joint damping compensated (`reacher_action`).
- LunarLander: gymnasium's own `heuristic`; `lander_todo` gives its two intermediate terms.
- Robot fishing: `tips.teachers.fishing.fishing_action` (the state teacher's plan through the arm's Jacobian).
"""

from __future__ import annotations

import math
from functools import lru_cache
from types import SimpleNamespace
from typing import Any

import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

from tips.tasks import CARTPOLE_HALF_LENGTH, REACHER_LINKS, Task
from tips.teachers.fishing import fishing_action

# ---------------------------------------------------------------------------- CartPole

# gymnasium CartPoleEnv constants
_GRAVITY, _M_CART, _M_POLE, _FORCE, _TAU = 9.8, 1.0, 0.1, 10.0, 0.02
_LQR_Q = np.diag([1.0, 1.0, 10.0, 1.0])
_LQR_R = 1.0


def cartpole_step(state: np.ndarray, force: float) -> np.ndarray:
    """One semi-implicit Euler step of gymnasium's CartPole from ``(x, xdot, theta, thetadot)``."""
    x, x_dot, theta, theta_dot = (float(v) for v in state)
    total = _M_CART + _M_POLE
    pml = _M_POLE * CARTPOLE_HALF_LENGTH
    cos, sin = math.cos(theta), math.sin(theta)
    temp = (force + pml * theta_dot**2 * sin) / total
    theta_acc = (_GRAVITY * sin - cos * temp) / (
        CARTPOLE_HALF_LENGTH * (4.0 / 3.0 - _M_POLE * cos**2 / total))
    x_acc = temp - pml * theta_acc * cos / total
    x_dot += _TAU * x_acc
    x += _TAU * x_dot
    theta_dot += _TAU * theta_acc
    theta += _TAU * theta_dot
    return np.array((x, x_dot, theta, theta_dot))


@lru_cache(maxsize=1)
def _cartpole_gain() -> np.ndarray:
    """LQR gain K (force = -K s) of the one-step dynamics linearised at the upright rest state."""
    zero, eps = np.zeros(4), 1e-5
    a = np.stack([(cartpole_step(eps * e, 0.0) - cartpole_step(-eps * e, 0.0)) / (2 * eps)
                  for e in np.eye(4)], axis=1)
    b = ((cartpole_step(zero, eps) - cartpole_step(zero, -eps)) / (2 * eps)).reshape(4, 1)
    p = _LQR_Q.copy()
    for _ in range(5000):  # Riccati iteration; converges in a few hundred steps
        k = np.linalg.solve(_LQR_R + b.T @ p @ b, b.T @ p @ a)
        p_next = _LQR_Q + a.T @ p @ (a - b @ k)
        if np.allclose(p_next, p, rtol=1e-12, atol=1e-12):
            break
        p = p_next
    return k.ravel()


def cartpole_force(obs: np.ndarray) -> float:
    """The LQR's continuous force (N, + = push right); its sign is the oracle's action."""
    return float(-_cartpole_gain() @ np.asarray(obs, dtype=np.float64)[:4])


def cartpole_action(obs: np.ndarray) -> int:
    """0 = push left, 1 = push right."""
    return int(cartpole_force(obs) > 0.0)


# ---------------------------------------------------------------------------- Reacher

# qacc ~ (200 a - qdot) / 1: gear 200, damping 1, armature 1 dominate the links' inertia
_REACHER_GEAR, _REACHER_DAMPING = 200.0, 1.0
_REACHER_KP, _REACHER_KD = 60.0, 14.0
_REACHER_LIMIT = 0.5


def joint_angles(obs: np.ndarray) -> np.ndarray:
    """Reacher joint angles (q0, q1) from the observation's cos/sin."""
    obs = np.asarray(obs, dtype=np.float64)
    return np.arctan2(obs[2:4], obs[0:2])


def reacher_tip(obs: np.ndarray) -> np.ndarray:
    """Fingertip (x, y) by forward kinematics (same as `tips.tasks.fingertip`, in numpy float64)."""
    q0, q1 = joint_angles(obs)
    l1, l2 = REACHER_LINKS
    return np.array((l1 * math.cos(q0) + l2 * math.cos(q0 + q1), l1 * math.sin(q0) + l2 * math.sin(q0 + q1)))


def reacher_tip_velocity(obs: np.ndarray) -> np.ndarray:
    """Fingertip velocity (m/s): the arm's Jacobian times the joint velocities obs[6:8]."""
    q0, q1 = joint_angles(obs)
    l1, l2 = REACHER_LINKS
    s0, s01, c0, c01 = math.sin(q0), math.sin(q0 + q1), math.cos(q0), math.cos(q0 + q1)
    jac = np.array(((-l1 * s0 - l2 * s01, -l2 * s01), (l1 * c0 + l2 * c01, l2 * c01)))
    return jac @ np.asarray(obs, dtype=np.float64)[6:8]


def reacher_target(obs: np.ndarray) -> np.ndarray:
    """Target (x, y): obs[4:6]."""
    return np.asarray(obs, dtype=np.float64)[4:6].copy()


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def reacher_action(obs: np.ndarray) -> np.ndarray:
    """Torques toward the inverse-kinematics solution nearest the current joint angles."""
    obs = np.asarray(obs, dtype=np.float64)
    q, qdot = joint_angles(obs), obs[6:8]
    tx, ty = reacher_target(obs)
    l1, l2 = REACHER_LINKS
    cos_elbow = np.clip((tx * tx + ty * ty - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)
    best: np.ndarray | None = None
    for elbow in (math.acos(cos_elbow), -math.acos(cos_elbow)):
        shoulder = math.atan2(ty, tx) - math.atan2(l2 * math.sin(elbow), l1 + l2 * math.cos(elbow))
        err = _wrap(np.array((shoulder, elbow)) - q)
        if best is None or np.abs(err).sum() < np.abs(best).sum():
            best = err
    assert best is not None
    torque = _REACHER_KP * best - _REACHER_KD * qdot + _REACHER_DAMPING * qdot
    return np.clip(torque / _REACHER_GEAR, -_REACHER_LIMIT, _REACHER_LIMIT).astype(np.float32)


# ---------------------------------------------------------------------------- LunarLander

# gymnasium's heuristic only reads env.unwrapped.continuous
_CONTINUOUS = SimpleNamespace(unwrapped=SimpleNamespace(continuous=True))


def lander_todo(obs: np.ndarray) -> tuple[float, float]:
    """gymnasium heuristic's ``(hover_todo, angle_todo)``: + = wants up / anticlockwise."""
    s = np.asarray(obs, dtype=np.float64)
    angle_targ = float(np.clip(s[0] * 0.5 + s[2] * 1.0, -0.4, 0.4))
    hover_targ = 0.55 * abs(s[0])
    angle_todo = (angle_targ - s[4]) * 0.5 - s[5] * 1.0
    hover_todo = (hover_targ - s[1]) * 0.5 - s[3] * 0.5
    if s[6] or s[7]:
        angle_todo, hover_todo = 0.0, -s[3] * 0.5
    return float(hover_todo), float(angle_todo)


def lander_action(obs: np.ndarray) -> np.ndarray:
    """gymnasium's continuous LunarLander heuristic."""
    return np.asarray(heuristic(_CONTINUOUS, np.asarray(obs, dtype=np.float64)), dtype=np.float32)


# ---------------------------------------------------------------------------- dispatch


def oracle_action(task: Task, obs: np.ndarray, env: Any = None) -> int | np.ndarray:
    """The expert's action for ``obs`` on ``task`` (``env`` is accepted for symmetry, not needed)."""
    del env
    if task.name == "cartpole":
        return cartpole_action(obs)
    if task.name == "reacher":
        return reacher_action(obs)
    if task.name == "lunarlander":
        return lander_action(obs)
    if task.name == "fishing":
        return fishing_action(obs)
    raise ValueError(f"no oracle for task {task.name!r}; tasks: cartpole, reacher, lunarlander, fishing")
