"""D-COACH, Algorithm 1 of the thesis: corrective binary feedback in action space.

    for t = 0, 1, ...:
        a_t = pi(s_t)
        h = the person's feedback on the action dimensions
        if h is given:
            a_label = clip(a_t + h * e, action bounds)   (discrete: the action h points to)
            update pi on (s_t, a_label), then on a batch from B
            append (s_t, a_label) to B
            execute a_label                              (the correction acts at once)
        else:
            execute a_t
        every T_update steps: update pi on a batch from B

With ``dcoach_label_state = "previous"`` (the old code) the label corrects the previous step:
(s_{t-1}, a_{t-1} + h * e), and pi(s_t) is executed after the update.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from tips.agents.base import Action, PolicyLearner, StepInfo, agent_seeds
from tips.feedback import Feedback
from tips.tasks import Task


class DCoachAgent:
    """Deep COACH with demonstration replay."""

    method = "dcoach"
    learns = True
    explores = False
    space = "action"

    def __init__(self, task: Task, seed: int) -> None:
        if task.discrete and task.action_dim != 2:
            raise ValueError(f"D-COACH on a discrete task needs exactly 2 actions (the sign of h names one); "
                             f"{task.name!r} has {task.action_dim}")
        self.task = task
        rng_seed, policy_seed = agent_seeds(seed, 2)
        self.rng = np.random.Generator(np.random.PCG64(rng_seed))
        self.learner = PolicyLearner(task, policy_seed, self.rng)
        if not task.discrete:
            self.low, self.high = task.action_bounds()
        self.t = 0
        self.last = StepInfo()
        self._previous: tuple[np.ndarray, Action] | None = None

    def prepare(self, env: gym.Env, explored: dict[str, Any] | None = None) -> None:
        """D-COACH needs no exploration phase."""

    def label(self, action: Action, h: np.ndarray) -> Action:
        """The corrected action: a + h * e clipped, or for a discrete task the action h names."""
        if self.task.discrete:
            return 1 if h[0] > 0 else 0 if h[0] < 0 else action
        return np.clip(action + h * self.task.dcoach_error, self.low, self.high).astype(np.float32)

    def act(self, obs: np.ndarray, feedback: Feedback) -> Action:
        task = self.task
        obs = np.asarray(obs, dtype=np.float32)
        action = self.learner.act(obs)
        if feedback.given:
            target = self._previous if task.dcoach_label_state == "previous" else (obs, action)
            if target is not None:
                s, a = target
                a_label = self.label(a, feedback.h)
                self.learner.update_pair(s, a_label, task.immediate_updates)
                self.learner.update_replay(task.replay_updates)
                self.learner.demos.append(obs=s, action=a_label)
                action = a_label if task.dcoach_label_state == "current" else self.learner.act(obs)
        self.t += 1
        if self.t % task.t_update == 0:
            self.learner.update_replay(1)
        self.last = StepInfo(feedback=feedback.given, demonstrated=False)
        self._previous = (obs, action)
        return action

    def observe(self, next_obs: np.ndarray) -> None:
        """D-COACH learns nothing from the transition itself."""

    def end_episode(self) -> None:
        self._previous = None

    def policy(self, obs: np.ndarray) -> Action:
        """The learnt policy alone: no feedback, no learning."""
        return self.learner.act(obs)

    def state_dict(self) -> dict[str, Any]:
        return {"t": self.t, "rng": self.rng.bit_generator.state, "previous": self._previous,
                "learner": self.learner.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.t = int(state["t"])
        self.rng.bit_generator.state = state["rng"]
        self._previous = state["previous"]
        self.learner.load_state_dict(state["learner"])
