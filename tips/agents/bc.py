"""Behavioural cloning (BC*): supervised learning of the task's policy network on demonstrations.

    pi = the task's policy network (policy_layers, leaky ReLU), Adam at policy_lr
    for epoch in 1 .. epochs:
        for each minibatch of policy_batch (s, a) pairs, in a fresh random order:
            loss = cross-entropy(pi(s), a)      (discrete)
                   MSE(pi(s), a)                (continuous; pi squashed into the action bounds)
            one Adam step on loss
        optional: with a held-out fraction, keep the weights of the best held-out loss and stop
        after ``patience`` epochs without improvement

The network and the loss are those of TIPS and D-COACH (`tips.models`), so BC* differs from them
only in where its labels come from: the participant's teleoperation.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch

from tips.agents.base import agent_seeds, policy_network
from tips.tasks import Task
from tips.training import adam


class BCPolicy:
    """A trained BC policy; ``policy(obs_batch)`` is what `tips.rollout.Evaluator.returns` calls."""

    def __init__(self, task: Task, net: torch.nn.Module, history: list[dict[str, float]] | None = None) -> None:
        self.task = task
        self.net = net
        self.history = history or []  # per epoch: train loss (and held-out loss)

    @classmethod
    def untrained(cls, task: Task, seed: int = 0) -> BCPolicy:
        """A freshly initialised policy network for ``task`` (for `load_state_dict`)."""
        return cls(task, policy_network(task, seed))

    @torch.no_grad()
    def policy(self, obs: np.ndarray) -> np.ndarray:
        """Actions for a batch of observations (int64 indices, or float32 vectors in the bounds)."""
        a = self.net.act(torch.as_tensor(np.asarray(obs, dtype=np.float32)))
        return a.numpy().astype(np.int64 if self.task.discrete else np.float32)

    def state_dict(self) -> dict[str, Any]:
        return {"net": self.net.state_dict(), "history": list(self.history)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["net"])
        self.history = list(state.get("history", []))


def as_targets(task: Task, actions: np.ndarray) -> torch.Tensor:
    """Demonstrated actions as loss targets: int64 indices (discrete) or float32 (n, action_dim)."""
    actions = np.asarray(actions)
    if task.discrete:
        return torch.as_tensor(actions.reshape(len(actions)).round().astype(np.int64))
    return torch.as_tensor(actions.reshape(len(actions), task.action_dim).astype(np.float32))


def train_bc(task: Task, obs: np.ndarray, actions: np.ndarray, epochs: int, seed: int,
             holdout: float = 0.0, patience: int = 20) -> BCPolicy:
    """Behavioural cloning of (obs, actions) with the task's network, optimiser and batch size.

    ``actions``: (n,) or (n, 1) action indices for a discrete task, (n, action_dim) otherwise.
    ``holdout`` > 0 keeps that fraction of the pairs out of training and returns the weights with
    the lowest held-out loss, stopping after ``patience`` epochs without improvement. Same
    arguments, same policy: the initialisation and the minibatch order come from ``seed``.
    """
    if len(obs) == 0:
        raise ValueError("train_bc needs at least one demonstration")
    if len(obs) != len(actions):
        raise ValueError(f"{len(obs)} observations but {len(actions)} actions")
    init_seed, batch_seed = agent_seeds(seed, 2)
    rng = np.random.Generator(np.random.PCG64(batch_seed))
    bc = BCPolicy.untrained(task, init_seed)
    net = bc.net
    optimiser = adam(net.parameters(), task.policy_lr)
    x = torch.as_tensor(np.asarray(obs, dtype=np.float32).reshape(len(obs), task.obs_dim))
    y = as_targets(task, actions)

    n_val = int(len(x) * holdout) if holdout > 0 else 0
    if n_val > 0:
        order = torch.as_tensor(rng.permutation(len(x)))
        x_val, y_val = x[order[:n_val]], y[order[:n_val]]
        x, y = x[order[n_val:]], y[order[n_val:]]
    best_loss, best_state, since_best = float("inf"), None, 0

    batch = task.policy_batch
    for _ in range(epochs):
        order = torch.as_tensor(rng.permutation(len(x)))
        total = 0.0
        for start in range(0, len(x), batch):
            idx = order[start:start + batch]
            loss = net.loss(x[idx], y[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(idx)
        record = {"train_loss": total / len(x)}
        if n_val > 0:
            with torch.no_grad():
                val = float(net.loss(x_val, y_val))
            record["val_loss"] = val
            if val < best_loss:
                best_loss, best_state, since_best = val, copy.deepcopy(net.state_dict()), 0
            else:
                since_best += 1
        bc.history.append(record)
        if n_val > 0 and since_best >= patience:
            break
    if best_state is not None:
        net.load_state_dict(best_state)
    net.eval()
    return bc
