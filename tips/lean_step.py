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

Known: gymnasium's ``Reacher-v5`` as `tips.tasks.Task.make_env` builds it (``TimeLimit``,
``OrderEnforcing``, ``PassiveEnvChecker``, optionally our ``FixedReacherTarget`` and ``ActionLimit``),
without rendering.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

from tips.tasks import ActionLimit, FixedReacherTarget

Step = Callable[[np.ndarray], tuple[np.ndarray, float, bool, bool, dict[str, Any]]]

_PASSING = (FixedReacherTarget,)  # wrappers whose step passes the action and the result through


def lean_step(env: gym.Env) -> Step | None:
    """``env.step``'s equal without gymnasium's Python around the physics, or None where ``env`` is not known."""
    chain = _chain(env)
    base = chain[-1]
    if type(base) is not ReacherEnv or base.render_mode is not None:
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
    return _reacher_step(env, base, chain[-2], orders[0], limits[0], clips[0] if clips else None)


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
        reward_dist = -np.linalg.norm(vec) * dist_weight
        reward_ctrl = -np.square(action).sum() * control_weight
        # TimeLimit.step
        limit._elapsed_steps += 1
        return obs, reward_dist + reward_ctrl, False, limit._elapsed_steps >= limit._max_episode_steps, {}

    return step
