"""The networks: forward dynamics model and policies (two hidden layers, leaky ReLU 0.2).

The forward dynamics model predicts the *change* of state, with inputs and outputs normalised by
statistics of the exploration data: a one-step change is tiny next to the state itself
(CartPole's actions move the pole tip by about +-0.002 per step), and an absolute model gets its
sign wrong far more often. `ForwardModel.predict` returns the absolute next state.

The policies see the raw state, or the state standardised by a fixed centre and scale of the task's
(`ScaledInputs`) where its dimensions differ by an order of magnitude (fishing).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import torch
from torch import nn

from tips.training import mlp_forward, mlp_gradients


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    """Fully connected network with leaky-ReLU (0.2) hidden layers and a linear output."""
    layers: list[nn.Module] = []
    last = in_dim
    for width in hidden:
        layers += [nn.Linear(last, int(width)), nn.LeakyReLU(0.2)]
        last = int(width)
    layers.append(nn.Linear(last, out_dim))
    net = nn.Sequential(*layers)
    with torch.no_grad():  # "random small weights" at the output: a near-neutral start
        net[-1].weight.mul_(0.1)
        net[-1].bias.zero_()
    return net


@contextmanager
def seeded(seed: int) -> Iterator[None]:
    """Run a block (network construction) with torch's generator seeded, restoring it after."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield


class ForwardModel(nn.Module):
    """f(s, a) -> s', parametrised as a normalised change of state.

    Inputs [s, a] (a one-hot for discrete actions) are standardised; the network predicts the
    standardised change ``(s' - s - mean) / std``. `fit_normaliser` sets the statistics from data.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp(obs_dim + act_dim, hidden, obs_dim)
        self.register_buffer("in_mean", torch.zeros(obs_dim + act_dim))
        self.register_buffer("in_std", torch.ones(obs_dim + act_dim))
        self.register_buffer("out_mean", torch.zeros(obs_dim))
        self.register_buffer("out_std", torch.ones(obs_dim))

    def fit_normaliser(self, inputs: torch.Tensor, deltas: torch.Tensor) -> None:
        self.in_mean.copy_(inputs.mean(0))
        self.in_std.copy_(inputs.std(0).clamp_min(1e-6))
        self.out_mean.copy_(deltas.mean(0))
        self.out_std.copy_(deltas.std(0).clamp_min(1e-8))

    def scaled_inputs(self, inputs: torch.Tensor) -> torch.Tensor:
        """[s, a] as the network sees them (normalised)."""
        return (inputs - self.in_mean) / self.in_std

    def scaled_deltas(self, deltas: torch.Tensor) -> torch.Tensor:
        """Changes of state as the network predicts them (normalised): its training targets."""
        return (deltas - self.out_mean) / self.out_std

    def normalised_delta(self, inputs: torch.Tensor) -> torch.Tensor:
        return mlp_forward(self.net, self.scaled_inputs(inputs))

    def loss(self, inputs: torch.Tensor, deltas: torch.Tensor) -> torch.Tensor:
        return nn.functional.mse_loss(self.normalised_delta(inputs), self.scaled_deltas(deltas))

    def gradients(self, inputs: torch.Tensor, deltas: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """`loss` and its gradients per parameter, as autograd gives them (`tips.training.mlp_gradients`)."""
        return mlp_gradients(self.net, self.scaled_inputs(inputs), "mse", self.scaled_deltas(deltas))

    def predict(self, obs: torch.Tensor, inputs: torch.Tensor) -> torch.Tensor:
        """Absolute next state for a batch; ``inputs`` is [obs, encoded action]."""
        return obs + self.normalised_delta(inputs) * self.out_std + self.out_mean


class ScaledInputs(nn.Module):
    """A policy's input standardisation, ``(obs - centre) / scale``, or the raw state when neither is given.

    The two are the task's (`Task.policy_obs_centre`, `Task.policy_obs_scale`), fixed and not learned: plain
    tensors outside the state dict, so a checkpoint holds the same entries with and without them.
    """

    def __init__(self, centre: Sequence[float] | None, scale: Sequence[float] | None) -> None:
        super().__init__()
        if (centre is None) != (scale is None):
            raise ValueError("an input centre needs a scale and a scale a centre")
        self._centre = None if centre is None else torch.tensor(centre, dtype=torch.float32)
        self._scale = None if scale is None else torch.tensor(scale, dtype=torch.float32)

    def inputs(self, obs: torch.Tensor) -> torch.Tensor:
        """The state as the network sees it."""
        return obs if self._centre is None else (obs - self._centre) / self._scale


class DiscretePolicy(ScaledInputs):
    """Logits over the actions; the action is the argmax (noise-free)."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int],
                 obs_centre: Sequence[float] | None = None, obs_scale: Sequence[float] | None = None) -> None:
        super().__init__(obs_centre, obs_scale)
        self.net = mlp(obs_dim, hidden, n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return mlp_forward(self.net, self.inputs(obs))

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        return self.forward(obs).argmax(-1)

    def loss(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return nn.functional.cross_entropy(self.forward(obs), actions.long())

    def gradients(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """`loss` and its gradients per parameter, as autograd gives them (`tips.training.mlp_gradients`)."""
        return mlp_gradients(self.net, self.inputs(obs), "cross_entropy", actions)


class ContinuousPolicy(ScaledInputs):
    """Deterministic action squashed into the action bounds by tanh; trained with MSE."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int], low: np.ndarray, high: np.ndarray,
                 obs_centre: Sequence[float] | None = None, obs_scale: Sequence[float] | None = None) -> None:
        super().__init__(obs_centre, obs_scale)
        self.net = mlp(obs_dim, hidden, act_dim)
        low_t = torch.as_tensor(low, dtype=torch.float32)
        high_t = torch.as_tensor(high, dtype=torch.float32)
        self.register_buffer("centre", (high_t + low_t) / 2)
        self.register_buffer("half_range", (high_t - low_t) / 2)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.centre + self.half_range * torch.tanh(mlp_forward(self.net, self.inputs(obs)))

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        return self.forward(obs)

    def loss(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return nn.functional.mse_loss(self.forward(obs), actions)

    def gradients(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """`loss` and its gradients per parameter, as autograd gives them (`tips.training.mlp_gradients`)."""
        return mlp_gradients(self.net, self.inputs(obs), "tanh_mse", actions, self.centre, self.half_range)
