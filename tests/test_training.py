"""The lean training step is torch's own arithmetic: losses, gradients, parameters and optimiser state
bit-identical to autograd + torch.optim.Adam (fused, as `tips.training.adam` makes it), for every kind
of model the agents train."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from torch import nn

from tips.models import ContinuousPolicy, DiscretePolicy, ForwardModel, mlp
from tips.training import AdamStep, adam, mlp_forward, mlp_gradients

SCALING = ((0.5, -1.0, 0.0, 2.0, 0.1, -0.3), (0.2, 3.0, 1.0, 0.5, 10.0, 1.5))  # a policy's input centre, scale


def _models(kind: str) -> tuple[nn.Module, nn.Module]:
    def make() -> nn.Module:
        torch.manual_seed(3)
        if kind == "fdm":
            model = ForwardModel(6, 2, (16, 16))
            model.fit_normaliser(torch.randn(500, 8) * 3 + 1, torch.randn(500, 6) * 0.01)
            return model
        scaling = SCALING if kind.endswith("scaled") else (None, None)
        if kind.startswith("discrete"):
            return DiscretePolicy(6, 2, (16, 16), *scaling)
        return ContinuousPolicy(6, 2, (32, 32), np.array([-0.5, -1.0]), np.array([0.5, 1.0]), *scaling)

    return make(), make()


def _batch(kind: str, rng: np.random.Generator, n: int) -> tuple[torch.Tensor, torch.Tensor]:
    x = torch.as_tensor(rng.normal(size=(n, 8 if kind == "fdm" else 6)), dtype=torch.float32)
    if kind == "fdm":
        y = torch.as_tensor(rng.normal(scale=0.01, size=(n, 6)), dtype=torch.float32)
    elif kind.startswith("discrete"):
        y = torch.as_tensor(rng.integers(0, 2, size=n), dtype=torch.float32)
    else:
        y = torch.as_tensor(rng.uniform(-0.5, 0.5, size=(n, 2)), dtype=torch.float32)
    return x, y


@pytest.mark.parametrize("kind", ["fdm", "discrete", "continuous", "discrete-scaled", "continuous-scaled"])
@pytest.mark.parametrize("by_hand", [True, False], ids=["hand-gradients", "autograd"])
def test_adam_step_matches_backward_and_adam_bit_for_bit(kind: str, by_hand: bool) -> None:
    reference, lean = _models(kind)
    opt_ref = torch.optim.Adam(reference.parameters(), lr=0.005, fused=True)
    opt_lean = adam(lean.parameters(), 0.005)
    step = AdamStep(opt_lean)
    rng = np.random.default_rng(0)
    for i in range(2000):
        x, y = _batch(kind, rng, 1 if i % 3 == 0 else 32)  # single pairs and batches, as the agents train
        loss = reference.loss(x, y)
        opt_ref.zero_grad()
        loss.backward()
        if by_hand:
            value, grads = lean.gradients(x, y)
            assert torch.equal(value, loss.detach())
            for p, g in zip(reference.parameters(), grads, strict=True):
                assert torch.equal(p.grad, g)
            step.apply(grads)
        else:
            step(lean.loss(x, y))
        opt_ref.step()
    for a, b in zip(reference.state_dict().values(), lean.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    ref_state, lean_state = opt_ref.state_dict(), opt_lean.state_dict()
    assert ref_state["param_groups"] == lean_state["param_groups"]
    for key, values in ref_state["state"].items():
        for name, tensor in values.items():
            assert torch.equal(tensor, lean_state["state"][key][name]), (key, name)
            assert tensor.dtype == lean_state["state"][key][name].dtype


@pytest.mark.parametrize("fused_writer", [True, False], ids=["fused-checkpoint", "foreach-checkpoint"])
def test_adam_step_continues_from_a_loaded_state(fused_writer: bool) -> None:
    """A checkpoint of torch's Adam (fused, or the foreach path of older checkpoints) resumes under
    AdamStep exactly as torch's fused Adam continues it."""
    reference, lean = _models("fdm")
    opt_ref = torch.optim.Adam(reference.parameters(), lr=0.01, fused=fused_writer or None)
    rng = np.random.default_rng(1)
    for _ in range(50):
        x, y = _batch("fdm", rng, 32)
        opt_ref.zero_grad()
        reference.loss(x, y).backward()
        opt_ref.step()
    lean.load_state_dict(copy.deepcopy(reference.state_dict()))
    opt_lean = adam(lean.parameters(), 0.01)
    step = AdamStep(opt_lean)  # built before the load, as the agents build it
    opt_lean.load_state_dict(copy.deepcopy(opt_ref.state_dict()))  # as from a checkpoint: no shared tensors
    opt_ref.param_groups[0]["fused"] = True
    for _ in range(50):
        x, y = _batch("fdm", rng, 32)
        opt_ref.zero_grad()
        reference.loss(x, y).backward()
        opt_ref.step()
        step(lean.loss(x, y))
    assert all(torch.equal(a, b) for a, b in zip(reference.parameters(), lean.parameters(), strict=True))


def test_adam_step_refuses_options_it_does_not_reproduce() -> None:
    net = mlp(3, (4,), 1)
    with pytest.raises(ValueError, match="default options"):
        AdamStep(torch.optim.Adam(net.parameters(), lr=0.01, weight_decay=0.1, fused=True))
    with pytest.raises(ValueError, match="default options"):
        AdamStep(torch.optim.Adam(net.parameters(), lr=0.01, amsgrad=True, fused=True))
    with pytest.raises(ValueError, match="fused=True"):
        AdamStep(torch.optim.Adam(net.parameters(), lr=0.01))


def test_hand_gradients_refuse_a_network_of_another_shape() -> None:
    net = nn.Sequential(nn.Linear(3, 4), nn.Tanh(), nn.Linear(4, 1))
    with pytest.raises(ValueError, match="Linear, LeakyReLU"):
        mlp_gradients(net, torch.zeros(2, 3), "mse", torch.zeros(2, 1))
    with pytest.raises(ValueError, match="unknown head"):
        mlp_gradients(mlp(3, (4,), 1), torch.zeros(2, 3), "huber", torch.zeros(2, 1))


def test_mlp_forward_equals_the_module_call() -> None:
    torch.manual_seed(0)
    net = mlp(5, (16, 16), 3)
    x = torch.randn(64, 5)
    assert torch.equal(mlp_forward(net, x), net(x))


@pytest.mark.parametrize("kind", ["discrete", "continuous"])
def test_a_policy_with_input_scaling_is_the_same_network_on_the_scaled_state(kind: str) -> None:
    """``(obs - centre) / scale`` goes into the network, in acting, the loss and the gradients alike, and
    the fixed scaling is not part of the state dict (a checkpoint has the same entries either way)."""
    plain, _ = _models(kind)
    scaled, _ = _models(f"{kind}-scaled")
    x, y = _batch(kind, np.random.default_rng(2), 64)
    centre, scale = (torch.tensor(v, dtype=torch.float32) for v in SCALING)
    x_scaled = (x - centre) / scale
    assert torch.equal(scaled(x), plain(x_scaled))
    assert torch.equal(scaled.act(x), plain.act(x_scaled))
    assert not torch.equal(scaled(x), plain(x))  # the scaling does change what the network sees
    assert torch.equal(scaled.loss(x, y), plain.loss(x_scaled, y))
    for a, b in zip(scaled.gradients(x, y)[1], plain.gradients(x_scaled, y)[1], strict=True):
        assert torch.equal(a, b)
    assert scaled.state_dict().keys() == plain.state_dict().keys()
    with pytest.raises(ValueError, match="centre needs a scale"):
        DiscretePolicy(6, 2, (16, 16), SCALING[0], None)
