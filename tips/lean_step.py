"""An environment's step without gymnasium's Python around the physics, for simulated participants'
episodes (the study's and the calibration fit's) and the policy's evaluation rollouts.

The policy's evaluation after every learning episode is most of a Reacher study's environment steps
(10 rollouts of 500 steps per episode), and in gymnasium's Reacher about half of a step is Python
around MuJoCo's ``mj_step``: five wrappers, ``do_simulation``'s checks, ``data.body(name)`` look-ups
and the reward's info dictionary. `lean_step` gives, for an environment whose whole wrapper chain it
knows, a function that does to the simulation exactly what ``env.step`` does - the same MuJoCo model
and data, the same calls in the same order on the same arrays - and returns the same observation,
reward, terminated and truncated, value for value (tests/test_lean_step.py holds it against
``env.step``); for any other environment it gives None, and the environment's own step is used.
Resets always go through the environment itself.

Known: gymnasium's ``Reacher-v5`` and continuous ``LunarLander-v3`` (without wind) as
`tips.tasks.Task.make_env` builds them (``TimeLimit``, ``OrderEnforcing``, ``PassiveEnvChecker``,
optionally our ``FixedReacherTarget`` and ``ActionLimit``), without rendering. LunarLander's step is
gymnasium's own code with its scalar numpy calls (``np.clip``, ``np.sign``, ``np.sqrt`` on one number)
done in Python floats, which give the same IEEE doubles, and the same draws from the environment's
generator in the same order.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.envs.box2d import lunar_lander as ll
from gymnasium.envs.box2d.lunar_lander import LunarLander
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

from tips.tasks import ActionLimit, FixedReacherTarget

Step = Callable[[np.ndarray], tuple[np.ndarray, float, bool, bool, dict[str, Any]]]

_PASSING = (FixedReacherTarget,)  # wrappers whose step passes the action and the result through


def lean_step(env: gym.Env) -> Step | None:
    """``env.step``'s equal without gymnasium's Python around the physics, or None where ``env`` is not known."""
    chain = _chain(env)
    base = chain[-1]
    known_base = type(base) is ReacherEnv or (type(base) is LunarLander and base.continuous and not base.enable_wind)
    if not known_base or base.render_mode is not None:
        return None
    wrappers = chain[:-1]
    limits = [w for w in wrappers if isinstance(w, TimeLimit)]
    orders = [w for w in wrappers if isinstance(w, OrderEnforcing)]
    clips = [w for w in wrappers if isinstance(w, ActionLimit)]
    known = all(isinstance(w, (*_PASSING, TimeLimit, OrderEnforcing, ActionLimit, PassiveEnvChecker))
                for w in wrappers)
    # ActionLimit clips before anything else sees the action; one TimeLimit ends the episode; the checker
    # wraps the environment itself
    if (not known or len(limits) != 1 or len(orders) != 1 or len(clips) > 1 or (clips and chain[0] is not clips[0])
            or not isinstance(chain[-2], PassiveEnvChecker)):
        return None
    clip = clips[0] if clips else None
    if type(base) is LunarLander:
        return _lander_step(env, base, chain[-2], orders[0], limits[0], clip)
    return _reacher_step(env, base, chain[-2], orders[0], limits[0], clip)


def step_of(env: gym.Env, lean: bool = True) -> Step:
    """The step to drive ``env`` with: `lean_step` where it knows ``env`` (and ``lean``), else ``env.step``."""
    return (lean_step(env) if lean else None) or env.step


def _chain(env: gym.Env) -> list[Any]:
    """``env`` and every environment it wraps, outermost first."""
    out = [env]
    while isinstance(out[-1], gym.Wrapper):
        out.append(out[-1].env)
    return out


def _reacher_step(env: gym.Env, sim: ReacherEnv, checker: PassiveEnvChecker, order: OrderEnforcing,
                  limit: TimeLimit, clip: ActionLimit | None) -> Step:
    model, data = sim.model, sim.data
    nu, frame_skip = model.nu, sim.frame_skip
    fingertip, target = data.body("fingertip").id, data.body("target").id
    dist_weight, control_weight = sim._reward_dist_weight, sim._reward_control_weight
    low, high = (clip.action_space.low, clip.action_space.high) if clip is not None else (None, None)

    def step(action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not (checker.checked_data_reuse and order._has_reset):
            return env.step(action)  # the checker's first two steps, or gymnasium's error before a reset
        if low is not None:
            action = np.minimum(np.maximum(action, low), high)  # ActionLimit.action
        if np.array(action).shape != (nu,):
            raise ValueError(f"Action dimension mismatch. Expected {(nu,)}, found {np.array(action).shape}")
        # MujocoEnv._step_mujoco_simulation
        data.ctrl[:] = action
        mujoco.mj_step(model, data, nstep=frame_skip)
        mujoco.mj_rnePostConstraint(model, data)
        # ReacherEnv._get_obs, then _get_rew
        qpos = data.qpos.flatten()
        vec = data.xpos[fingertip] - data.xpos[target]  # gymnasium computes it twice, the same each time
        obs = np.concatenate([np.cos(qpos[:2]), np.sin(qpos[:2]), qpos[2:], data.qvel.flatten()[:2], vec[:2]])
        reward_dist = -np.sqrt(vec.dot(vec)) * dist_weight  # np.linalg.norm of a 1-d float array, its own two calls
        reward_ctrl = -np.square(action).sum() * control_weight
        # TimeLimit.step
        limit._elapsed_steps += 1
        return obs, reward_dist + reward_ctrl, False, limit._elapsed_steps >= limit._max_episode_steps, {}

    return step


# LunarLander's constants, grouped as gymnasium's step groups them
_HALF_W = ll.VIEWPORT_W / ll.SCALE / 2
_HALF_H = ll.VIEWPORT_H / ll.SCALE / 2
_LEG_DOWN = ll.LEG_DOWN / ll.SCALE
_MAIN_Y = ll.MAIN_ENGINE_Y_LOCATION / ll.SCALE


def _lander_step(env: gym.Env, sim: LunarLander, checker: PassiveEnvChecker, order: OrderEnforcing,
                 limit: TimeLimit, clip: ActionLimit | None) -> Step:
    low, high = (clip.action_space.low, clip.action_space.high) if clip is not None else (None, None)
    scale, fps = ll.SCALE, ll.FPS
    main_power, side_power = ll.MAIN_ENGINE_POWER, ll.SIDE_ENGINE_POWER
    away, height = ll.SIDE_ENGINE_AWAY, ll.SIDE_ENGINE_HEIGHT

    def step(action: np.ndarray) -> tuple[np.ndarray, Any, bool, bool, dict[str, Any]]:
        if not (checker.checked_data_reuse and order._has_reset):
            return env.step(action)  # the checker's first two steps, or gymnasium's error before a reset
        if low is not None:
            action = np.minimum(np.maximum(action, low), high)  # ActionLimit.action
        if np.shape(action) != (2,):
            return env.step(action)  # gymnasium's own handling of an odd action
        # np.clip(action, -1, +1).astype(np.float64), one number at a time (NaN stays NaN)
        a0, a1 = float(action[0]), float(action[1])
        a0 = -1.0 if a0 < -1.0 else (1.0 if a0 > 1.0 else a0)
        a1 = -1.0 if a1 < -1.0 else (1.0 if a1 > 1.0 else a1)
        lander = sim.lander
        angle = lander.angle
        tip0, tip1 = math.sin(angle), math.cos(angle)
        side0, side1 = -tip1, tip0
        uniform = sim.np_random.uniform  # a reset with a seed makes a new generator
        d0 = uniform(-1.0, +1.0) / scale
        d1 = uniform(-1.0, +1.0) / scale

        m_power = 0.0
        if a0 > 0.0:
            m_power = (a0 + 1.0) * 0.5  # a0 is in (0, 1] here: the clip to [0, 1] changes nothing
            ox = tip0 * (_MAIN_Y + 2 * d0) + side0 * d1
            oy = -tip1 * (_MAIN_Y + 2 * d0) - side1 * d1
            position = lander.position
            lander.ApplyLinearImpulse((-ox * main_power * m_power, -oy * main_power * m_power),
                                      (position[0] + ox, position[1] + oy), True)
        s_power = 0.0
        if abs(a1) > 0.5:
            direction = 1.0 if a1 > 0.0 else -1.0  # np.sign; a1 is not 0 or NaN here
            s_power = abs(a1)  # in (0.5, 1] here: the clip to [0.5, 1] changes nothing
            ox = tip0 * d0 + side0 * (3 * d1 + direction * away / scale)
            oy = -tip1 * d0 - side1 * (3 * d1 + direction * away / scale)
            position = lander.position
            at = (position[0] + ox - tip0 * 17 / scale, position[1] + oy + tip1 * height / scale)
            lander.ApplyLinearImpulse((-ox * side_power * s_power, -oy * side_power * s_power), at, True)

        sim.world.Step(1.0 / fps, 6 * 30, 2 * 30)

        pos, vel = lander.position, lander.linearVelocity
        legs = sim.legs
        state = [
            (pos.x - _HALF_W) / _HALF_W,
            (pos.y - (sim.helipad_y + _LEG_DOWN)) / _HALF_H,
            vel.x * _HALF_W / fps,
            vel.y * _HALF_H / fps,
            lander.angle,
            20.0 * lander.angularVelocity / fps,
            1.0 if legs[0].ground_contact else 0.0,
            1.0 if legs[1].ground_contact else 0.0,
        ]
        shaping = np.float64(
            -100 * math.sqrt(state[0] * state[0] + state[1] * state[1])
            - 100 * math.sqrt(state[2] * state[2] + state[3] * state[3])
            - 100 * abs(state[4])
            + 10 * state[6]
            + 10 * state[7]
        )
        reward: Any = 0
        if sim.prev_shaping is not None:
            reward = shaping - sim.prev_shaping
        sim.prev_shaping = shaping
        reward -= m_power * 0.30
        reward -= s_power * 0.03
        terminated = False
        if sim.game_over or abs(state[0]) >= 1.0:
            terminated = True
            reward = -100
        if not lander.awake:
            terminated = True
            reward = +100
        # TimeLimit.step
        limit._elapsed_steps += 1
        return (np.array(state, dtype=np.float32), reward, terminated, limit._elapsed_steps >= limit._max_episode_steps,
                {})

    return step
