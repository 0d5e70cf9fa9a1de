"""Robot fishing: swing a ball on a thread into a cup with an LBR iiwa 7 restricted to the x-z plane.

The model is `tips/assets/fishing.xml` (joints 2, 4, 6; a ball on a 0.30 m thread; a cup with two side
supports on a stand). One step of the environment is ``CONTROL_DT`` = 0.1 s (50 physics steps of 2 ms):

- action: relative joint-angle changes (rad) for joints 2, 4, 6, each in [-0.3, 0.3] (the old code's
  bound). The new reference is ``clip(ref + a, 0, 90 deg)``, reached by a ramp over the step at no more
  than the joints' top speeds (`MAX_SPEED`); a change that would take the end effector below
  ``min_ee_height`` anywhere on the ramp is shortened until it does not (the whole change is dropped
  if need be), so the ball cannot reach the floor;
- observation (12): joint angles q2, q4, q6 (rad) and their velocities, ball x, z and its velocities,
  end-effector x, z. The joints come from the robot's encoders and the ball from a camera in the real
  set-up (the paper's state); the end effector is the flange by forward kinematics of the measured
  angles, i.e. the point the participant moves. It is redundant with q (the task's features and the
  FDM use q), and kept so that the stored data show it directly;
- reward: ``-||a|| - ||ball - cup||``, with ``a`` the executed change (what is sent to the robot after
  the joint, speed and height limits: pushing against a limit costs nothing) and the cup's point
  where a resting ball's centre lies;
- episodes: each reset puts the arm in its home pose with the ball hanging still, then makes a random
  start motion (three random targets near home, at the joints' speed limits), so every episode starts
  with the ball swinging differently; no termination (the task's TimeLimit ends the episode: 300 steps
  = 30 s);
- info: ``in_cup`` (the ball's centre between the cup's walls, below the rim), ``success`` (in the cup
  and slower than 5 cm/s: it rests there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import torch

MODEL_XML = "fishing.xml"
CONTROL_DT = 0.1  # s per environment step
ACTION_LIMIT = 0.3  # rad: the old code's bound on a relative joint-angle change
JOINT_LIMITS = (0.0, math.pi / 2)  # rad, every joint
# Top speeds of axes A2, A4, A6 of the LBR iiwa 7 R800 (98, 130, 180 deg/s, as KUKA's data sheet gives
# them; not checked against the sheet here). The arm never moves a joint faster.
MAX_SPEED = np.radians((98.0, 130.0, 180.0))
BASE_HEIGHT = 0.340  # m: base to joint 2
SEGMENTS = (0.400, 0.400, 0.126)  # m: joint 2 to 4, joint 4 to 6, joint 6 to the flange
MIN_EE_HEIGHT = 0.38  # m: lowest flange height; the hanging ball's bottom is then 6 cm above the floor
HOME = np.radians((10.0, 60.0, 90.0))  # end effector at about (0.49, 0.75)
START_TARGETS = 3  # random targets of the start motion
START_SPREAD = 0.3  # rad: each target is HOME + U(-spread, spread) per joint
REST_SPEED = 0.05  # m/s: below this a ball in the cup rests
HEIGHT_MARGIN = 0.001  # m: the reference keeps this above the limit, for the servo's lag


def end_effector(q: np.ndarray) -> np.ndarray:
    """Flange (x, z) in m from joint angles (..., 3): forward kinematics of the planar chain."""
    q = np.asarray(q, dtype=np.float64)
    a1 = q[..., 0]
    a2 = a1 + q[..., 1]
    a3 = a2 + q[..., 2]
    l1, l2, l3 = SEGMENTS
    x = l1 * np.sin(a1) + l2 * np.sin(a2) + l3 * np.sin(a3)
    z = BASE_HEIGHT + l1 * np.cos(a1) + l2 * np.cos(a2) + l3 * np.cos(a3)
    return np.stack((x, z), axis=-1)


def end_effector_velocity(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Flange velocity (x, z) in m/s: the chain's Jacobian times the joint velocities."""
    q, dq = np.asarray(q, dtype=np.float64), np.asarray(dq, dtype=np.float64)
    a = np.cumsum(q)
    w = np.cumsum(dq)
    vx = sum(length * math.cos(a[i]) * w[i] for i, length in enumerate(SEGMENTS))
    vz = sum(-length * math.sin(a[i]) * w[i] for i, length in enumerate(SEGMENTS))
    return np.array((vx, vz))


def end_effector_torch(obs: torch.Tensor) -> torch.Tensor:
    """Flange (x, z) from the joint angles obs[..., 0:3], batched in torch (the task's feedback features).

    Exact for a predicted state too: the FDM's predicted joint angles go through the true kinematics.
    """
    a1 = obs[..., 0]
    a2 = a1 + obs[..., 1]
    a3 = a2 + obs[..., 2]
    l1, l2, l3 = SEGMENTS
    x = l1 * torch.sin(a1) + l2 * torch.sin(a2) + l3 * torch.sin(a3)
    z = BASE_HEIGHT + l1 * torch.cos(a1) + l2 * torch.cos(a2) + l3 * torch.cos(a3)
    return torch.stack((x, z), dim=-1)


def model_path() -> Path:
    """Path of the MJCF in the package data."""
    return Path(__file__).resolve().parents[1] / "assets" / MODEL_XML


@dataclass(frozen=True)
class Scene:
    """Where things are (m, in the x-z plane), read from the model: what a person at the task sees."""

    cup_x: float  # the cup's centre line
    cup_bottom: float  # top of the cup's bottom: a resting ball's lowest point
    cup_rim: float
    cup_half_width: float  # inner half-width
    cup_target: tuple[float, float]  # the reward's cup point: a resting ball's centre
    thread_length: float
    ball_radius: float

    def ball_in_cup(self, ball: np.ndarray) -> bool:
        """The ball's centre between the cup's walls and below its rim."""
        return bool(abs(float(ball[0]) - self.cup_x) < self.cup_half_width - self.ball_radius + 1e-3
                    and float(ball[1]) < self.cup_rim)


@lru_cache(maxsize=1)
def scene() -> Scene:
    """The task's geometry from `tips/assets/fishing.xml` (loaded once)."""
    m = mujoco.MjModel.from_xml_path(str(model_path()))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    cup_x = float(d.body("cup").xpos[0])
    wall, bottom = m.geom("cup_wall_front").id, m.geom("cup_bottom").id
    target = d.site("cup_target").xpos
    return Scene(cup_x=cup_x, cup_bottom=float(m.geom_pos[bottom, 2] + m.geom_size[bottom, 2]),
                 cup_rim=float(m.geom_pos[wall, 2] + m.geom_size[wall, 2]),
                 cup_half_width=float(m.geom_pos[wall, 0] - m.geom_size[wall, 0]),
                 cup_target=(float(target[0]), float(target[2])),
                 thread_length=float(m.tendon_range[m.tendon("thread").id, 1]),
                 ball_radius=float(m.geom_size[m.geom("ball").id, 0]))


class FishingEnv(gym.Env):
    """The robot fishing task; see the module docstring."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1 / CONTROL_DT))}

    def __init__(self, render_mode: str | None = None, min_ee_height: float = MIN_EE_HEIGHT,
                 width: int = 480, height: int = 360) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r} is not supported; allowed: None, 'rgb_array'")
        self.render_mode = render_mode
        self.model = mujoco.MjModel.from_xml_path(str(model_path()))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.n_substeps = int(round(CONTROL_DT / m.opt.timestep))
        self.arm_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in ("j2", "j4", "j6")])
        self.arm_qvel = np.array([m.jnt_dofadr[m.joint(n).id] for n in ("j2", "j4", "j6")])
        self.ball_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in ("ball_x", "ball_z")])
        self.ball_qvel = np.array([m.jnt_dofadr[m.joint(n).id] for n in ("ball_x", "ball_z")])
        self.scene = scene()
        if not min_ee_height > self.scene.thread_length + self.scene.ball_radius:
            raise ValueError(f"min_ee_height {min_ee_height} m would let the ball touch the floor; allowed: "
                             f"> {self.scene.thread_length + self.scene.ball_radius:.3f} m (thread + ball radius)")
        self.min_ee_height = float(min_ee_height)
        self.action_space = gym.spaces.Box(-ACTION_LIMIT, ACTION_LIMIT, shape=(3,), dtype=np.float32)
        high = np.full(12, np.inf, dtype=np.float32)
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self._width, self._height = width, height
        self._renderer: mujoco.Renderer | None = None

    # ---- the arm

    def _ramp_end(self, ref: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Where the reference can go this step: limits, top speeds, then the end-effector height."""
        target = np.clip(ref + action, *JOINT_LIMITS)
        end = ref + np.clip(target - ref, -MAX_SPEED * CONTROL_DT, MAX_SPEED * CONTROL_DT)
        fractions = np.linspace(1.0, 0.0, 21)  # candidate shares of the change, largest first
        along = np.linspace(0.0, 1.0, 9)[1:]  # points checked on each candidate ramp
        points = ref + (fractions[:, None, None] * along[None, :, None]) * (end - ref)
        ok = (end_effector(points)[..., 1] >= self.min_ee_height + HEIGHT_MARGIN).all(axis=1)
        share = fractions[np.argmax(ok)] if ok.any() else 0.0
        return ref + share * (end - ref)

    def _advance(self, action: np.ndarray) -> np.ndarray:
        """Run one step toward ``ref + action``; the change of the reference actually commanded."""
        d = self.data
        ref = d.act[:3].copy()
        executed = self._ramp_end(ref, action) - ref
        velocity = executed / CONTROL_DT
        d.ctrl[:3] = velocity
        d.ctrl[3:6] = velocity
        mujoco.mj_step(self.model, d, nstep=self.n_substeps)
        d.ctrl[:] = 0.0
        return executed

    # ---- gymnasium

    def _obs(self) -> np.ndarray:
        d = self.data
        q = d.qpos[self.arm_qpos]
        ee = end_effector(q)
        return np.concatenate((q, d.qvel[self.arm_qvel], d.qpos[self.ball_qpos], d.qvel[self.ball_qvel],
                               ee)).astype(np.float32)

    def _ball(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        return d.qpos[self.ball_qpos].copy(), d.qvel[self.ball_qvel].copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.arm_qpos] = HOME
        d.act[:3] = HOME
        ee = end_effector(HOME)
        d.qpos[self.ball_qpos] = (ee[0], ee[1] - self.scene.thread_length)  # hanging still, the thread taut
        mujoco.mj_forward(m, d)
        for _ in range(START_TARGETS):
            goal = np.clip(HOME + self.np_random.uniform(-START_SPREAD, START_SPREAD, 3), *JOINT_LIMITS)
            for _ in range(int(self.np_random.integers(3, 7))):  # 0.3-0.6 s toward the goal
                self._advance(np.clip(goal - d.act[:3], -ACTION_LIMIT, ACTION_LIMIT))
        return self._obs(), self._info()

    def _info(self) -> dict[str, Any]:
        ball, velocity = self._ball()
        in_cup = self.scene.ball_in_cup(ball)
        return {"in_cup": in_cup, "success": in_cup and float(np.linalg.norm(velocity)) < REST_SPEED}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(3), -ACTION_LIMIT, ACTION_LIMIT)
        executed = self._advance(a)
        ball, _ = self._ball()
        reward = -float(np.linalg.norm(executed)) - float(np.linalg.norm(ball - np.asarray(self.scene.cup_target)))
        return self._obs(), reward, False, False, self._info()

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self._height, self._width)
        self._renderer.update_scene(self.data, camera="side")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
