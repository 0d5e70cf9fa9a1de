"""TIPS, Algorithm 3 of the thesis: teaching a policy with corrective feedback in state space.

    explore N_e steps with pi_e, store (s, a, s') in E, train the FDM f
    for each episode, for t = 0, 1, ...:
        h = the person's feedback on the features phi
        if h is given:
            phi_des = phi(s_t) + h * e
            a_des = argmin_a || phi(f(s_t, a)) - phi_des ||   (N_a candidates, tie -> least change)
            append (s_t, a_des) to D
            update pi on (s_t, a_des), then on a batch from D     (immediate + replay updates)
            execute a_des                                         (the correction acts at once)
        else:
            execute pi(s_t)
        append (s_t, a_t, s_t+1) to E
        every T_update steps: update pi on a batch from D
    after each episode: update f from E (switchable: the old code froze it)
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from tips.agents.base import Action, PolicyLearner, StepInfo, agent_seeds
from tips.dynamics import Dynamics
from tips.feedback import Feedback
from tips.tasks import Task


class TipsAgent:
    """Teaching Imitative Policies in State-space."""

    method = "tips"
    learns = True
    explores = True
    space = "state"

    def __init__(self, task: Task, seed: int) -> None:
        self.task = task
        rng_seed, fdm_seed, policy_seed = agent_seeds(seed, 3)
        self.rng = np.random.Generator(np.random.PCG64(rng_seed))
        self.dynamics = Dynamics(task, fdm_seed, self.rng)
        self.learner = PolicyLearner(task, policy_seed, self.rng)
        self.t = 0
        self.last = StepInfo()

    def prepare(self, env: gym.Env, explored: dict[str, Any] | None = None) -> None:
        """The exploration phase: N_e samples and the first FDM fit; or, given ``explored``
        (`tips.dynamics.explore_once`), that shared one."""
        self.dynamics.prepare(env, explored)

    def act(self, obs: np.ndarray, feedback: Feedback) -> Action:
        task = self.task
        if feedback.given:
            action = self.dynamics.choose_action(obs, feedback.h)
            self.learner.demos.append(obs=obs, action=action)
            self.learner.update_pair(obs, action, task.immediate_updates)
            self.learner.update_replay(task.replay_updates)
        else:
            action = self.learner.act(obs)
        self.t += 1
        if self.t % task.t_update == 0:
            self.learner.update_replay(1)
        self.last = StepInfo(feedback=feedback.given, demonstrated=feedback.given)
        self.dynamics.executed(obs, action)
        return action

    def observe(self, next_obs: np.ndarray) -> None:
        """The outcome of the last action: (s, a, s') goes into E."""
        self.dynamics.observe(next_obs)

    def end_episode(self) -> None:
        self.dynamics.end_episode()

    def policy(self, obs: np.ndarray) -> Action:
        """The learnt policy alone: no feedback, no learning."""
        return self.learner.act(obs)

    def state_dict(self) -> dict[str, Any]:
        return {"t": self.t, "rng": self.rng.bit_generator.state,
                "dynamics": self.dynamics.state_dict(), "learner": self.learner.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.t = int(state["t"])
        self.rng.bit_generator.state = state["rng"]
        self.dynamics.load_state_dict(state["dynamics"])
        self.learner.load_state_dict(state["learner"])
