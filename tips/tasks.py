"""The paper's three tasks and its robot-fishing task: environment, feedback features, keys, Table 4.1.

A `Task` is a frozen pydantic dataclass: every field has its type and finite bounds, and checks
that span fields (features for the environment, keys for the feedback dimensions) name the exact
field. `get_task(name, **overrides)` returns the registered task with any field replaced by name
(this is what a protocol does); unknown names and bad values raise `TaskConfigError` (a
`ValueError`) naming the field and what is allowed. `build_task` is the same but raises pydantic's
`ValidationError` (or `tips.validation.FieldErrors`), for callers that word and locate errors.

Environment changes are small gymnasium wrappers, composed by `Task.make_env`:
`PoleAngleLimit` and `CartPoleIntegrator` (CartPole), `FixedReacherTarget` and `ActionLimit`
(Reacher), plus gymnasium's own `TimeLimit` for every episode limit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Literal

import gymnasium as gym
import numpy as np
import torch
from pydantic import Field, PlainValidator, ValidationError, model_validator
from pydantic.dataclasses import dataclass

from tips.envs import FISHING_ID
from tips.envs.fishing import end_effector_torch
from tips.validation import STRICT, FieldErrors, Listed, one_line, scalar


class TaskConfigError(ValueError):
    """A task name, field name or field value that is not allowed."""


# --------------------------------------------------------------------------- wrappers


class PoleAngleLimit(gym.Wrapper):
    """CartPole fails when the pole leans more than ``degrees`` from vertical (gymnasium: 12)."""

    def __init__(self, env: gym.Env, degrees: float) -> None:
        super().__init__(env)
        sim = env.unwrapped
        sim.theta_threshold_radians = math.radians(degrees)
        high = sim.observation_space.high.copy()
        high[2] = 2 * sim.theta_threshold_radians  # gymnasium's convention: twice the limit
        sim.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.observation_space = sim.observation_space


class CartPoleIntegrator(gym.Wrapper):
    """Selects CartPole's integrator; 'semi-implicit euler' lets one step move the cart."""

    def __init__(self, env: gym.Env, integrator: str) -> None:
        super().__init__(env)
        env.unwrapped.kinematics_integrator = integrator


class FixedReacherTarget(gym.Wrapper):
    """Reacher's target at the same ``(x, y)`` in every episode; the arm's start stays random."""

    def __init__(self, env: gym.Env, target: tuple[float, float]) -> None:
        super().__init__(env)
        self.target = np.asarray(target, dtype=np.float64)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict]:
        _, info = self.env.reset(**kwargs)
        sim = self.env.unwrapped
        qpos = sim.data.qpos.copy()
        qvel = sim.data.qvel.copy()
        qpos[2:4] = self.target
        qvel[2:4] = 0.0
        sim.set_state(qpos, qvel)
        sim.goal = self.target.copy()
        return sim._get_obs(), info  # re-read: the observation before set_state is stale


class ActionLimit(gym.ActionWrapper):
    """Limits a Box action space to ``fraction`` of its range (Reacher: 50 %), clipping."""

    def __init__(self, env: gym.Env, fraction: float) -> None:
        super().__init__(env)
        space = env.action_space
        self.action_space = gym.spaces.Box(
            low=(space.low * fraction).astype(np.float32),
            high=(space.high * fraction).astype(np.float32),
            dtype=np.float32,
        )

    def action(self, action: np.ndarray) -> np.ndarray:
        # np.minimum(np.maximum()) is np.clip, value for value, at a third of its cost on two numbers
        return np.minimum(np.maximum(action, self.action_space.low), self.action_space.high)


# --------------------------------------------------------------------------- features

CARTPOLE_HALF_LENGTH = 0.5
REACHER_LINKS = (0.1, 0.11)


def pole_tip(obs: torch.Tensor) -> torch.Tensor:
    """Horizontal position of the pole tip: x + 2 * half_length * sin(theta)."""
    return (obs[..., 0] + 2.0 * CARTPOLE_HALF_LENGTH * torch.sin(obs[..., 2])).unsqueeze(-1)


def fingertip(obs: torch.Tensor) -> torch.Tensor:
    """Reacher fingertip (x, y) by forward kinematics from cos/sin of the joint angles.

    Exact, unlike ``data.body('fingertip').xpos``, which lags the joint angles by one substep.
    """
    c0, c1, s0, s1 = obs[..., 0], obs[..., 1], obs[..., 2], obs[..., 3]
    c01 = c0 * c1 - s0 * s1
    s01 = s0 * c1 + c0 * s1
    l1, l2 = REACHER_LINKS
    return torch.stack((l1 * c0 + l2 * c01, l1 * s0 + l2 * s01), dim=-1)


def fishing_observed_ee(obs: torch.Tensor) -> torch.Tensor:
    """Robot fishing: the observed end-effector (x, z), obs[10:12] (the FDM must learn their change)."""
    return obs[..., [10, 11]]


def lander_velocity(obs: torch.Tensor) -> torch.Tensor:
    """LunarLander vertical velocity and angular velocity (obs[3], obs[5]): one step can move them."""
    return obs[..., [3, 5]]


def lander_position(obs: torch.Tensor) -> torch.Tensor:
    """LunarLander vertical position and angle (obs[1], obs[4]), as the paper's text says."""
    return obs[..., [1, 4]]


FEATURES: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "pole_tip": pole_tip,
    "fingertip": fingertip,
    "lander_velocity": lander_velocity,
    "lander_position": lander_position,
    "fishing_ee": end_effector_torch,
    "fishing_observed_ee": fishing_observed_ee,
}
FEATURE_ENVS: dict[str, str] = {
    "pole_tip": "CartPole-v1",
    "fingertip": "Reacher-v5",
    "lander_velocity": "LunarLander-v3",
    "lander_position": "LunarLander-v3",
    "fishing_ee": FISHING_ID,
    "fishing_observed_ee": FISHING_ID,
}
"""The environment whose observation each feature reads (on another one it means nothing)."""
WRAPPER_ENVS: dict[str, str] = {"pole_limit_deg": "CartPole-v1", "integrator": "CartPole-v1",
                                "fixed_target": "Reacher-v5"}
"""Task fields that change one environment only (their wrapper reaches into its simulator)."""

EXPLORATION_POLICIES = ("uniform", "sparse", "held")
TELEOP_IDLE = ("random", "zero", "fixed")
COST_NORMS = ("l2", "l1")


# --------------------------------------------------------------------------- the task

KeyName = Annotated[str, Field(min_length=1, max_length=24)]  # a browser key name, as the page sends it
KeyBindings = Annotated[dict[KeyName, Annotated[tuple[int, int], Listed]], Field(min_length=1, max_length=16)]
Texts = Annotated[tuple[Annotated[str, Field(max_length=200)], ...], Listed, Field(max_length=16)]
Layers = Annotated[tuple[Annotated[int, Field(ge=1, le=4096)], ...], Listed, Field(min_length=1, max_length=8)]
Bounded = Annotated[float, Field(ge=-1e9, le=1e9)]
EnvValue = Annotated[bool | int | float | str, PlainValidator(scalar)]


@dataclass(frozen=True, config=STRICT)
class Task:
    """Everything about one task that the methods, the teachers and the study need.

    Table 4.1 of the thesis gives e, N_e, N_a, layer sizes, learning rates, batch sizes and
    T_update; REFERENCE.md the rest. Key bindings map a browser key name to ``(dim, sign)``.
    The upper bounds are far beyond any sensible setting; they exist so that no typo (1e18
    episodes of exploration) reaches a run.
    """

    name: str = Field(min_length=1, max_length=40)
    env_id: str = Field(min_length=1, max_length=100)
    max_steps: int = Field(ge=1, le=100_000)
    step_ms: int = Field(ge=1, le=10_000)
    discrete: bool = Field()
    obs_dim: int = Field(ge=1, le=1000)
    action_dim: int = Field(ge=1, le=100)  # discrete: number of actions; continuous: dimensions
    features: str = Field()
    feature_labels: Texts = Field()
    state_keys: KeyBindings = Field()
    action_keys: KeyBindings = Field()
    key_help_state: Texts = Field()
    key_help_action: Texts = Field()
    return_range: Annotated[tuple[Bounded, Bounded], Listed] = Field()
    error_constant: float = Field(gt=0, le=100)  # e of TIPS: the state change one key press asks for
    n_explore: int = Field(ge=0, le=1_000_000)  # N_e
    n_action_samples: int = Field(ge=1, le=100_000)  # N_a; a discrete task evaluates every action
    dcoach_error: float | None = Field(None, gt=0, le=100)  # e of D-COACH in action units; None: feedback picks
    hold_key: KeyName | None = None
    teleop_action_step: float = Field(1.0, gt=0, le=100)  # action-space teleoperation: action = step * h
    teleop_idle: Literal[TELEOP_IDLE] = "zero"  # type: ignore[valid-type]  (no key: random, zero, fixed)
    teleop_idle_action: Annotated[tuple[Annotated[float, Field(ge=-1000, le=1000)], ...], Listed,
                                  Field(max_length=100)] = ()
    env_kwargs: dict[Annotated[str, Field(max_length=100)], EnvValue] = Field(default_factory=dict, max_length=32)
    pole_limit_deg: float | None = Field(None, gt=0, lt=90)
    integrator: Literal["euler", "semi-implicit euler"] | None = None
    fixed_target: Annotated[tuple[Annotated[float, Field(ge=-1, le=1)], Annotated[float, Field(ge=-1, le=1)]],
                            Listed] | None = None
    action_fraction: float = Field(1.0, gt=0, le=1)
    exploration: Literal[EXPLORATION_POLICIES] = "uniform"  # type: ignore[valid-type]
    exploration_hold: int = Field(1, ge=1, le=10_000)  # 'held': steps a random action is held; 'sparse': k-th
    exploration_reset: int = Field(0, ge=0, le=1_000_000)  # steps between resets in exploration; 0: episode end
    fdm_layers: Layers = (64, 64)
    policy_layers: Layers = (32, 32)
    fdm_lr: float = Field(0.005, gt=0, le=1)
    policy_lr: float = Field(0.005, gt=0, le=1)
    fdm_batch: int = Field(32, ge=1, le=100_000)
    policy_batch: int = Field(32, ge=1, le=100_000)
    # ours, not from the paper or the old code: passes over E after exploration (CartPole's old 60 measured no
    # better: one-step sign accuracy 0.955 vs 0.956 at 30, TIPS 8/8 at 1.00 either way)
    fdm_epochs: int = Field(30, ge=0, le=10_000)
    # ours, not measured against alternatives: batch steps on E after every episode (Algorithm 3 gives no number)
    fdm_updates_per_episode: int = Field(200, ge=0, le=100_000)
    update_fdm_every_episode: bool = True  # False: the old code's frozen model
    t_update: int = Field(10, ge=1, le=100_000)
    immediate_updates: int = Field(1, ge=0, le=1000)  # policy steps on (s, a_des) per feedback: Algorithm 3
    replay_updates: int = Field(1, ge=0, le=1000)  # policy steps on a batch of D per feedback: Algorithm 3
    demo_buffer_size: int = Field(4000, ge=1, le=10_000_000)
    cost_norm: Literal[COST_NORMS] = "l2"  # type: ignore[valid-type]
    tie_tolerance: float = Field(0.01, ge=0, le=100)  # ties: costs within this fraction of e of the best
    dcoach_label_state: Literal["current", "previous"] = "current"  # 'previous': the old code's label on s_{t-1}
    goal: str = Field("", max_length=500)  # what the participant is asked to achieve, in their words
    failure: str = Field("the round ended", max_length=200)  # what an early end (terminated) means
    # state dimensions the FDM models (None: all; the rest are predicted unchanged)
    fdm_state: Annotated[tuple[Annotated[int, Field(ge=0, le=999)], ...], Listed,
                         Field(min_length=1, max_length=1000)] | None = None
    # what the policies subtract from each state dimension and divide it by (None: the raw state); ours, for
    # a state whose dimensions differ by an order of magnitude (fishing: ball speeds against flange positions)
    policy_obs_centre: Annotated[tuple[Bounded, ...], Listed, Field(min_length=1, max_length=1000)] | None = None
    policy_obs_scale: Annotated[tuple[Annotated[float, Field(gt=0, le=1e9)], ...], Listed,
                                Field(min_length=1, max_length=1000)] | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Task:
        problems = _inconsistencies(self)
        if problems:
            raise FieldErrors(problems)
        return self

    # ---- environment

    def make_env(self, render_mode: str | None = None) -> gym.Env:
        """The gymnasium environment with this task's changes applied."""
        kwargs = dict(self.env_kwargs)
        if render_mode is not None:
            kwargs["render_mode"] = render_mode
        env = gym.make(self.env_id, max_episode_steps=self.max_steps, **kwargs)
        if self.pole_limit_deg is not None:
            env = PoleAngleLimit(env, self.pole_limit_deg)
        if self.integrator is not None:
            env = CartPoleIntegrator(env, self.integrator)
        if self.fixed_target is not None:
            env = FixedReacherTarget(env, self.fixed_target)
        if self.action_fraction != 1.0:
            env = ActionLimit(env, self.action_fraction)
        return env

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high bounds of a continuous action after the action limit."""
        if self.discrete:
            raise TaskConfigError(f"task {self.name!r} has discrete actions: no bounds")
        space = gym.make(self.env_id, **self.env_kwargs).action_space
        return space.low * self.action_fraction, space.high * self.action_fraction

    # ---- features and normalisation

    @property
    def n_features(self) -> int:
        return len(self.feature_labels)

    @property
    def feature_fn(self) -> Callable[[torch.Tensor], torch.Tensor]:
        return FEATURES[self.features]

    def phi(self, obs: np.ndarray | torch.Tensor) -> np.ndarray:
        """Feedback features of one or many observations, as numpy."""
        t = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
        return self.feature_fn(t).numpy()

    def normalise_return(self, ret: float | np.ndarray) -> float | np.ndarray:
        """Return mapped so that the range's min is 0 and max is 1 (not clipped)."""
        lo, hi = self.return_range
        return (np.asarray(ret, dtype=np.float64) - lo) / (hi - lo)

    @property
    def action_shape(self) -> tuple[int, ...]:
        return () if self.discrete else (self.action_dim,)

    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(self))


def _inconsistencies(task: Task) -> list[tuple[tuple[Any, ...], str]]:
    """Checks that span fields, each located at the field to change."""
    out: list[tuple[tuple[Any, ...], str]] = []
    lo, hi = task.return_range
    if not lo < hi:
        out.append((("return_range",), f"{[lo, hi]!r} is not allowed; expected [min, max] with min < max"))
    if task.features not in FEATURES:
        out.append((("features",), f"unknown feature {task.features!r}; allowed: {', '.join(FEATURES)}"))
    else:
        out.extend(_feature_problems(task))
    if task.discrete and task.action_dim != 2:
        out.append((("action_dim",), f"{task.action_dim} is not allowed; a discrete task has exactly 2 actions: "
                                     "one feedback sign names one of them (D-COACH's label, action-space keys)"))
    if task.discrete and task.dcoach_error is not None:
        out.append((("dcoach_error",), "a discrete task takes null: the feedback picks the action"))
    if not task.discrete and task.dcoach_error is None:
        out.append((("dcoach_error",), "a continuous task needs a number > 0"))
    for name, dims in (("state_keys", len(task.feature_labels)),
                       ("action_keys", 1 if task.discrete else task.action_dim)):
        for key, (dim, sign) in getattr(task, name).items():
            if not (0 <= dim < dims and sign in (-1, 1)):
                out.append(((name, key), f"[{dim}, {sign}] is not allowed; expected [dimension, sign] with a "
                                         f"dimension 0..{dims - 1} and a sign -1 or 1"))
    for name, env in WRAPPER_ENVS.items():
        if getattr(task, name) is not None and task.env_id != env:
            out.append(((name,), f"applies to {env} only, not to {task.env_id}; expected null here"))
    if task.discrete and task.action_fraction != 1.0:
        out.append((("action_fraction",), "a discrete task has no action range to limit; expected 1"))
    if task.fdm_state is not None and (len(set(task.fdm_state)) != len(task.fdm_state)
                                       or any(i >= task.obs_dim for i in task.fdm_state)):
        out.append((("fdm_state",), f"{list(task.fdm_state)!r} is not allowed; expected distinct state "
                                    f"dimensions 0..{task.obs_dim - 1}, or null (all)"))
    if (task.policy_obs_centre is None) != (task.policy_obs_scale is None):
        missing = "policy_obs_scale" if task.policy_obs_scale is None else "policy_obs_centre"
        out.append(((missing,), "policy_obs_centre and policy_obs_scale go together; expected both or neither"))
    for name in ("policy_obs_centre", "policy_obs_scale"):
        values = getattr(task, name)
        if values is not None and len(values) != task.obs_dim:
            out.append(((name,), f"{len(values)} numbers are not allowed; expected one per state dimension "
                                 f"({task.obs_dim}), or null"))
    if task.teleop_idle == "fixed" and len(task.teleop_idle_action) != task.action_dim:
        out.append((("teleop_idle_action",), f"'fixed' idle needs {task.action_dim} values, one per action "
                                             f"dimension; got {len(task.teleop_idle_action)}"))
    return out


def _feature_problems(task: Task) -> list[tuple[tuple[Any, ...], str]]:
    """The feature must read this environment's observation and give one value per label."""
    env = FEATURE_ENVS.get(task.features)
    if env != task.env_id:
        fitting = [f for f, e in FEATURE_ENVS.items() if e == task.env_id]
        return [(("features",), f"{task.features!r} reads the observation of {env or 'no declared environment'}, "
                                f"not of {task.env_id}; allowed here: {', '.join(fitting) or 'none'}")]
    try:
        shape = tuple(FEATURES[task.features](torch.zeros(1, task.obs_dim)).shape)
    except (IndexError, RuntimeError) as exc:
        return [(("features",), f"{task.features!r} cannot read an observation of {task.obs_dim} values: {exc}")]
    if shape != (1, len(task.feature_labels)):
        return [(("feature_labels",), f"{len(task.feature_labels)} labels, but {task.features!r} gives "
                                      f"{shape[-1]} values; expected one label per value")]
    return []


# --------------------------------------------------------------------------- the registry

ARROWS_LR = {"ArrowLeft": (0, -1), "ArrowRight": (0, 1)}
ARROWS_XY = {"ArrowLeft": (0, -1), "ArrowRight": (0, 1), "ArrowDown": (1, -1), "ArrowUp": (1, 1)}

CARTPOLE = Task(
    name="cartpole",
    env_id="CartPole-v1",
    max_steps=200,
    step_ms=75,
    discrete=True,
    obs_dim=4,
    action_dim=2,
    pole_limit_deg=40.0,
    integrator="semi-implicit euler",
    features="pole_tip",
    feature_labels=("pole tip left/right",),
    state_keys=dict(ARROWS_LR),
    action_keys=dict(ARROWS_LR),
    key_help_state=("Left/Right: move the tip of the pole left or right",),
    key_help_action=("Left/Right: push the cart left or right",),
    teleop_idle="random",
    goal="Keep the pole upright for as long as you can, until the round's time is up.",
    failure="the pole fell",
    return_range=(0.0, 200.0),
    error_constant=0.1,
    n_explore=500,
    n_action_samples=2,
    dcoach_error=None,
    fdm_layers=(16, 16),
    policy_layers=(16, 16),
    fdm_batch=16,
    policy_batch=16,
)

REACHER = Task(
    name="reacher",
    env_id="Reacher-v5",
    max_steps=500,
    step_ms=50,
    discrete=False,
    obs_dim=10,
    action_dim=2,
    fixed_target=(-0.11977868, 0.11620387),
    action_fraction=0.5,
    features="fingertip",
    feature_labels=("fingertip left/right", "fingertip down/up"),
    state_keys=dict(ARROWS_XY),
    hold_key="z",
    action_keys={"ArrowLeft": (0, 1), "ArrowRight": (0, -1), "ArrowUp": (1, 1), "ArrowDown": (1, -1)},
    key_help_state=(
        "Arrows: move the fingertip left, right, up or down",
        "Z: hold the fingertip still where it is",
    ),
    key_help_action=(
        "Left/Right: turn the first joint anticlockwise/clockwise",
        "Up/Down: turn the second joint anticlockwise/clockwise",
    ),
    teleop_action_step=0.2,
    teleop_idle="zero",
    goal="Bring the green fingertip of the arm to the red dot and keep it there.",
    failure="the round ended",
    return_range=(-100.0, 0.0),
    error_constant=0.008,
    n_explore=10_000,
    n_action_samples=500,
    tie_tolerance=0.1,  # the FDM's one-step tip error (~0.5 mm) is ~0.06 e: closer costs are ties
    dcoach_error=0.15,
    fdm_layers=(64, 64),
    policy_layers=(32, 32),
)

LUNARLANDER = Task(
    name="lunarlander",
    env_id="LunarLander-v3",
    env_kwargs={"continuous": True},
    max_steps=1000,
    step_ms=80,
    discrete=False,
    obs_dim=8,
    action_dim=2,
    features="lander_velocity",
    feature_labels=("lander down/up", "lander rotate"),
    state_keys={"ArrowDown": (0, -1), "ArrowUp": (0, 1), "ArrowLeft": (1, 1), "ArrowRight": (1, -1)},
    action_keys={"ArrowUp": (0, 1), "ArrowDown": (0, -1), "ArrowLeft": (1, -1), "ArrowRight": (1, 1)},
    key_help_state=(
        "Up/Down: make the lander go up or down",
        "Left/Right: rotate the lander anticlockwise/clockwise (keys combine)",
    ),
    key_help_action=(
        "Up: fire the main engine; Down: less main engine (off)",
        "Left/Right: fire the side engines (keys combine)",
    ),
    teleop_action_step=1.0,
    teleop_idle="fixed",
    goal="Land the lander gently on the pad between the two flags, upright.",
    failure="the lander crashed, flew off or came to rest",
    teleop_idle_action=(-1.0, 0.0),
    return_range=(-300.0, 250.0),
    error_constant=0.15,
    n_explore=20_000,
    n_action_samples=500,
    dcoach_error=1.0,
    # the old code's exploration, not the text's random policy: measured (8 seeds, 1 + 1 updates) TIPS reached
    # 0.58 normalised with each random action held 5 steps and 0.37 with a new one every step (paired by seed:
    # +0.21, sd 0.28, better on 6 of 8). The old code's 5 immediate + 5 replay updates per feedback are not
    # kept: 0.66 vs 0.58 (paired +0.07, sd 0.29, better on 5 of 8: no evidence of a difference) at five times
    # the step time; `immediate_updates: 5, replay_updates: 5` selects them
    exploration="held",
    exploration_hold=5,
    fdm_layers=(64, 64),
    policy_layers=(32, 32),
)

# Robot fishing (the KUKA validation task, sections 4.2.2 and 5.3): tips/envs/fishing.py. The features are
# the flange's (x, z) by forward kinematics of the joint angles, so a predicted state's features are
# exact kinematics of its predicted angles ('fishing_observed_ee': the observed x, z instead).
FISHING = Task(
    name="fishing",
    env_id=FISHING_ID,
    max_steps=300,  # 30 s at 0.1 s per step
    step_ms=100,
    discrete=False,
    obs_dim=12,
    action_dim=3,
    features="fishing_ee",
    feature_labels=("end effector back/forward", "end effector down/up"),
    state_keys=dict(ARROWS_XY),
    hold_key="z",
    action_keys={"q": (0, 1), "a": (0, -1), "w": (1, 1), "s": (1, -1), "e": (2, 1), "d": (2, -1)},
    key_help_state=(
        "Left/Right: move the end of the arm back or forward",
        "Up/Down: move the end of the arm up or down (keys combine)",
        "Z: hold the arm still where it is",
    ),
    key_help_action=(
        "Q/A: tilt the shoulder (joint 2) forward/back",
        "W/S: bend the elbow (joint 4) forward/back",
        "E/D: bend the wrist (joint 6) forward/back",
    ),
    teleop_action_step=0.05,
    teleop_idle="zero",
    return_range=(-50.0, 0.0),  # the real robot's returns ran from -45 to -8; our oracle: about -18
    error_constant=0.05,
    n_explore=5000,
    n_action_samples=1000,
    dcoach_error=0.05,
    fdm_layers=(32, 32),
    policy_layers=(32, 32),
    fdm_epochs=100,  # 30 passes leave a one-step flange error of ~1 cm; 100: ~5 mm (0.1 e)
    fdm_state=(0, 1, 2),  # the joint angles: an FDM "in the joint-angle space"
    tie_tolerance=0.1,  # costs within 5 mm are ties: the least joint motion among them
    # mean and sd of the exploration phase's states (seeds 0-2, rounded), so that ball speeds (sd ~2 m/s) do not
    # drown flange positions (sd ~0.2 m) in the policy's inputs; benchmarks.fishing_labels measures the effect
    policy_obs_centre=(0.47, 0.75, 0.78, 0.0, 0.0, 0.0, 0.59, 0.60, 0.0, 0.0, 0.59, 0.75),
    policy_obs_scale=(0.36, 0.48, 0.52, 1.25, 1.47, 1.56, 0.22, 0.31, 1.8, 2.0, 0.17, 0.25),
    goal="Swing the ball on its thread into the cup and let it come to rest there.",
    failure="the round ended",
)

TASKS: dict[str, Task] = {t.name: t for t in (CARTPOLE, REACHER, LUNARLANDER, FISHING)}


ENV_FIELDS = ("env_id", "env_kwargs", "obs_dim", "action_dim", "discrete")
"""Fields that must agree with the gymnasium environment: changing one makes `build_task` check it."""


def build_task(name: str, overrides: Mapping[str, Any]) -> Task:
    """The registered task ``name`` with fields replaced by ``overrides`` (lists are accepted for tuples).

    Raises `TaskConfigError` for an unknown task, `FieldErrors` for unknown fields or an environment
    that does not match, and pydantic's `ValidationError` for values a field does not allow.
    """
    if name not in TASKS:
        raise TaskConfigError(f"unknown task {name!r}; tasks: {', '.join(TASKS)}")
    known = [f.name for f in dataclasses.fields(Task) if f.name != "name"]
    strangers = [k for k in overrides if k not in known]
    if strangers:
        raise FieldErrors([((k,), f"unknown field {k!r}; fields: {', '.join(known)}") for k in strangers])
    task = dataclasses.replace(TASKS[name], **overrides)
    changed = [k for k in ENV_FIELDS if k in overrides]
    if changed:
        problem = _env_mismatch(task)
        if problem:
            raise FieldErrors([((changed[-1],), problem)])
    return task


def get_task(name: str, **overrides: Any) -> Task:
    """`build_task` for code: every problem as one `TaskConfigError` that names the task and the field."""
    try:
        return build_task(name, overrides)
    except (ValidationError, FieldErrors) as exc:
        raise TaskConfigError(f"task {name!r}: {one_line(exc)}") from None


def _env_mismatch(task: Task) -> str | None:
    """What is wrong between the task's environment settings and the environment gymnasium makes."""
    try:
        env = gym.make(task.env_id, **task.env_kwargs)
    except Exception as exc:  # gymnasium raises many kinds for an unknown id or a wrong keyword
        return f"gymnasium cannot make {task.env_id!r} with {task.env_kwargs!r}: {type(exc).__name__}: {exc}"
    try:
        obs, act = env.observation_space, env.action_space
    finally:
        env.close()
    if obs.shape != (task.obs_dim,):
        return f"the environment's observations have shape {obs.shape}, but obs_dim is {task.obs_dim}"
    if task.discrete != isinstance(act, gym.spaces.Discrete):
        return f"the environment's actions are {'discrete' if isinstance(act, gym.spaces.Discrete) else 'continuous'}"
    n = act.n if isinstance(act, gym.spaces.Discrete) else (act.shape or (0,))[0]
    if n != task.action_dim:
        return f"the environment has {n} action{'s' if task.discrete else ' dimensions'}, but action_dim is " \
               f"{task.action_dim}"
    return None
