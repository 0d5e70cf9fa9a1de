"""What the agents share: seeding, the policy network and its learner with the demonstration buffer D, step info."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from tips.buffers import ArrayBuffer
from tips.models import ContinuousPolicy, DiscretePolicy, seeded
from tips.tasks import Task
from tips.training import AdamStep, adam

Action = Any  # int for a discrete task, float32 array for a continuous one


@dataclass
class StepInfo:
    """What the last `act` did: feedback used, whether (s, a) is a demonstration of the person."""

    feedback: bool = False
    demonstrated: bool = False


def agent_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent 32-bit seeds derived from one agent seed (numpy SeedSequence)."""
    return [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(n)]


def policy_network(task: Task, seed: int) -> DiscretePolicy | ContinuousPolicy:
    """A freshly initialised policy network for ``task`` (layers, action bounds, input scaling), seeded."""
    with seeded(seed):
        if task.discrete:
            return DiscretePolicy(task.obs_dim, task.action_dim, task.policy_layers,
                                  task.policy_obs_centre, task.policy_obs_scale)
        low, high = task.action_bounds()
        return ContinuousPolicy(task.obs_dim, task.action_dim, task.policy_layers, low, high,
                                task.policy_obs_centre, task.policy_obs_scale)


def as_obs(obs: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(np.asarray(obs, dtype=np.float32))


class PolicyLearner:
    """The policy pi, its Adam optimiser and the demonstration buffer D (FIFO).

    Updates are supervised: cross-entropy on the action index (discrete) or MSE (continuous).
    Replay steps sample a batch of ``policy_batch`` pairs from D, and only run once D holds one.
    """

    def __init__(self, task: Task, seed: int, rng: np.random.Generator) -> None:
        self.task = task
        self.rng = rng
        self.net = policy_network(task, seed)
        self.optimiser = adam(self.net.parameters(), task.policy_lr)
        self._adam = AdamStep(self.optimiser)
        self.demos = ArrayBuffer({"obs": (task.obs_dim,), "action": task.action_shape},
                                 capacity=task.demo_buffer_size)

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> Action:
        """The policy's action for one observation, or an array of actions for a batch."""
        a = self.net.act(as_obs(obs))
        if self.task.discrete:
            return int(a) if a.ndim == 0 else a.numpy()
        return a.numpy().astype(np.float32)

    def _step(self, obs: torch.Tensor, actions: torch.Tensor) -> None:
        self._adam.apply(self.net.gradients(obs, actions)[1])

    def update_pair(self, obs: np.ndarray, action: Action, steps: int) -> None:
        """``steps`` updates on the single pair (s, a)."""
        o = as_obs(obs).unsqueeze(0)
        a = torch.as_tensor(np.asarray(action, dtype=np.float32)).reshape(1, *self.task.action_shape)
        for _ in range(steps):
            self._step(o, a)

    def update_replay(self, steps: int) -> None:
        """``steps`` updates on batches sampled from D, if D holds a batch yet."""
        if len(self.demos) < self.task.policy_batch:
            return
        for _ in range(steps):
            batch = self.demos.sample(self.rng, self.task.policy_batch)
            self._step(torch.as_tensor(batch["obs"]), torch.as_tensor(batch["action"]))

    def state_dict(self) -> dict[str, Any]:
        return {"net": self.net.state_dict(), "optimiser": self.optimiser.state_dict(),
                "demos": self.demos.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["net"])
        self.optimiser.load_state_dict(state["optimiser"])
        self.demos.load_state_dict(state["demos"])
