"""Teleoperation: the person drives the task directly; no policy is learnt.

Action space: keys map to fixed actions, ``action = teleop_action_step * h`` per dimension (CartPole:
left/right pushes). With no key held the task's idle rule applies: ``random`` (CartPole, as in the
old code: a random action that is not a demonstration), ``zero`` (Reacher) or ``fixed``
(LunarLander: engines off, (-1, 0)).

State space: TIPS's action choice without a policy. Each step the person's signs h on the
features go through the FDM's indirect inverse dynamics; with no key held, h = 0 (keep the features
where they are). The FDM is explored and updated exactly as in TIPS.

Both record (s, a) demonstrations for BC and GAIL: every step whose action the person chose.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from tips.agents.base import Action, StepInfo, agent_seeds
from tips.dynamics import Dynamics
from tips.feedback import Feedback
from tips.tasks import Task


class _Teleoperation:
    learns = False
    explores = False  # whether `prepare` explores (and can start from a shared exploration instead)

    def __init__(self, task: Task) -> None:
        self.task = task
        self.last = StepInfo()

    def policy(self, obs: np.ndarray) -> Action:
        raise TypeError(f"{type(self).__name__} learns no policy: there is nothing to evaluate")


class ActionTeleop(_Teleoperation):
    """Teleoperation in action space."""

    method = "teleop_action"
    space = "action"

    def __init__(self, task: Task, seed: int) -> None:
        super().__init__(task)
        (rng_seed,) = agent_seeds(seed, 1)
        self.rng = np.random.Generator(np.random.PCG64(rng_seed))

    def prepare(self, env: gym.Env, explored: dict[str, Any] | None = None) -> None:
        """Nothing to prepare."""

    def act(self, obs: np.ndarray, feedback: Feedback) -> Action:
        task = self.task
        if feedback.given:
            h = feedback.h
            if task.discrete:
                action: Action = 1 if h[0] > 0 else 0
            else:
                action = (task.teleop_action_step * np.asarray(h, dtype=np.float32)).astype(np.float32)
            self.last = StepInfo(feedback=True, demonstrated=True)
            return action
        if task.teleop_idle == "random":
            action = (int(self.rng.integers(task.action_dim)) if task.discrete
                      else self.rng.uniform(*task.action_bounds()).astype(np.float32))
        elif task.teleop_idle == "zero":
            action = 0 if task.discrete else np.zeros(task.action_dim, dtype=np.float32)
        else:
            action = np.asarray(task.teleop_idle_action, dtype=np.float32)
        self.last = StepInfo(feedback=False, demonstrated=task.teleop_idle != "random")
        return action

    def observe(self, next_obs: np.ndarray) -> None:
        """Nothing is learnt from transitions."""

    def end_episode(self) -> None:
        """Nothing is learnt between episodes."""

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]


class StateTeleop(_Teleoperation):
    """Teleoperation in state space through the FDM's indirect inverse dynamics."""

    method = "teleop_state"
    space = "state"
    explores = True

    def __init__(self, task: Task, seed: int) -> None:
        super().__init__(task)
        rng_seed, fdm_seed = agent_seeds(seed, 2)
        self.rng = np.random.Generator(np.random.PCG64(rng_seed))
        self.dynamics = Dynamics(task, fdm_seed, self.rng)

    def prepare(self, env: gym.Env, explored: dict[str, Any] | None = None) -> None:
        """The exploration phase: N_e samples and the first FDM fit, as in TIPS (or the shared ``explored``)."""
        self.dynamics.prepare(env, explored)

    def act(self, obs: np.ndarray, feedback: Feedback) -> Action:
        h = feedback.h if feedback.given else np.zeros(self.task.n_features, dtype=np.int8)
        action = self.dynamics.choose_action(obs, h)
        self.last = StepInfo(feedback=feedback.given, demonstrated=True)
        self.dynamics.executed(obs, action)
        return action

    def observe(self, next_obs: np.ndarray) -> None:
        """The outcome of the last action: (s, a, s') goes into E."""
        self.dynamics.observe(next_obs)

    def end_episode(self) -> None:
        self.dynamics.end_episode()

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "dynamics": self.dynamics.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.dynamics.load_state_dict(state["dynamics"])
