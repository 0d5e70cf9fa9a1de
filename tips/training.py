"""Small-network training without the per-call machinery: torch's own arithmetic, a fraction of the time.

The networks here are tiny (two hidden layers of 16-64 units, batches of 16-32), so a training step
costs far more in Python, dispatcher and autograd-engine overhead than in arithmetic:
``loss.backward(); optimiser.step()`` spends ~0.4 ms per step around a few microseconds of work.

- `AdamStep` performs exactly the operations of `torch.optim.Adam` with its default options (its
  foreach path, which on the CPU runs the same per-tensor kernels as the single-tensor path) on the
  optimiser's own state.
- `mlp_gradients` computes a plain MLP's loss and parameter gradients with the very backward kernels
  autograd would call, in the order it calls them (``mse_loss_backward``, ``leaky_relu_backward``,
  ``tanh_backward``, ``nll_loss_backward``, ``_log_softmax_backward_data``, and for each linear layer
  the ``mm`` layouts of autograd's addmm backward).
- `mlp_forward` calls each layer's ``forward`` without the module-call hooks.

Parameters, gradients and optimiser state dicts are bit-identical to autograd + `torch.optim.Adam`
(tests/test_training.py compares them over thousands of steps of each model), so checkpoints and
stored data do not depend on which of the two ran.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

aten = torch.ops.aten

# The options `AdamStep` reproduces; any other setting is refused rather than silently ignored.
_ADAM_DEFAULTS = {"weight_decay": 0, "amsgrad": False, "maximize": False, "capturable": False,
                  "differentiable": False, "fused": None, "decoupled_weight_decay": False}
_ONE = torch.ones(())  # autograd's seed gradient of a scalar loss


class AdamStep:
    """One Adam step of ``optimiser``: `apply` given the gradients, or call it with a loss (autograd).

    Bit-identical to ``optimiser.zero_grad(); loss.backward(); optimiser.step()`` for an optimiser with
    one parameter group and default options (float learning rate and betas), on the CPU. Parameters'
    ``.grad`` are left untouched (they are never read: the optimiser is only stepped through here).
    """

    def __init__(self, optimiser: torch.optim.Adam) -> None:
        if len(optimiser.param_groups) != 1:
            raise ValueError("AdamStep needs an optimiser with exactly one parameter group")
        group = optimiser.param_groups[0]
        odd = {k: group.get(k) for k, v in _ADAM_DEFAULTS.items() if group.get(k, v) != v}
        if odd or not isinstance(group["lr"], float):
            raise ValueError(f"AdamStep reproduces Adam's default options only; this optimiser has {odd or group}")
        self.optimiser = optimiser
        self.group = group
        self.params: list[torch.Tensor] = list(group["params"])

    def _state(self) -> tuple[list[torch.Tensor], list[torch.Tensor], list[torch.Tensor]]:
        """The optimiser's state tensors (created as Adam creates them on its first step)."""
        state = self.optimiser.state
        steps, avgs, squares = [], [], []
        for p in self.params:
            s = state[p]
            if len(s) == 0:
                s["step"] = torch.tensor(0.0, dtype=torch.get_default_dtype())
                s["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                s["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
            steps.append(s["step"])
            avgs.append(s["exp_avg"])
            squares.append(s["exp_avg_sq"])
        return steps, avgs, squares

    def __call__(self, loss: torch.Tensor) -> None:
        self.apply(torch.autograd.grad(loss, self.params))

    @torch.no_grad()
    def apply(self, grads: Sequence[torch.Tensor]) -> None:
        """Adam's update with ``grads`` (one per parameter, in the optimiser's order)."""
        grads = list(grads)
        steps, avgs, squares = self._state()
        group = self.group
        lr, eps = group["lr"], group["eps"]
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._foreach_lerp_(avgs, grads, 1 - beta1)
        torch._foreach_mul_(squares, beta2)
        torch._foreach_addcmul_(squares, grads, grads, 1 - beta2)
        counts = [s.item() for s in steps]
        step_size = [(lr / (1 - beta1 ** n)) * -1 for n in counts]
        correction = [(1 - beta2 ** n) ** 0.5 for n in counts]
        denominator = torch._foreach_sqrt(squares)
        torch._foreach_div_(denominator, correction)
        torch._foreach_add_(denominator, eps)
        torch._foreach_addcdiv_(self.params, avgs, denominator, step_size)


def mlp_forward(net: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """``net(x)`` for a plain sequential network, calling each layer's ``forward`` directly (no hooks)."""
    for layer in net:
        x = layer.forward(x)
    return x


def _layers(net: nn.Sequential) -> tuple[list[nn.Linear], list[float]]:
    """The linear layers and the slopes of the leaky ReLUs between them; ValueError for another shape."""
    layers = list(net)
    linear = layers[0::2]
    slopes = layers[1::2]
    if (len(layers) % 2 != 1 or not all(isinstance(m, nn.Linear) and m.bias is not None for m in linear)
            or not all(isinstance(m, nn.LeakyReLU) and not m.inplace for m in slopes)):
        raise ValueError("mlp_gradients takes Linear, LeakyReLU, ..., Linear (tips.models.mlp)")
    return linear, [m.negative_slope for m in slopes]


@torch.no_grad()
def mlp_gradients(net: nn.Sequential, x: torch.Tensor, head: str, target: torch.Tensor,
                  centre: torch.Tensor | None = None,
                  half_range: torch.Tensor | None = None) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """The loss of ``net`` on a batch ``x`` (n, in) and its gradients, one per ``net.parameters()``.

    ``head``: ``"mse"`` (mean squared error of the output against ``target``), ``"tanh_mse"`` (of
    ``centre + half_range * tanh(output)``: `tips.models.ContinuousPolicy`) or ``"cross_entropy"``
    (of the output as logits against class indices ``target``: `tips.models.DiscretePolicy`).
    """
    linear, slopes = _layers(net)
    inputs, pre = [x], []
    h = x
    for i, layer in enumerate(linear):
        h = F.linear(h, layer.weight, layer.bias)
        if i < len(slopes):
            pre.append(h)
            h = F.leaky_relu(h, slopes[i])
            inputs.append(h)
    if head == "mse":
        loss = F.mse_loss(h, target)
        g = aten.mse_loss_backward(_ONE, h, target, 1)
    elif head == "tanh_mse":
        squashed = torch.tanh(h)
        out = centre + half_range * squashed
        loss = F.mse_loss(out, target)
        g = aten.mse_loss_backward(_ONE, out, target, 1)
        g = aten.tanh_backward(g * half_range, squashed)
    elif head == "cross_entropy":
        labels = target.long()
        logp = F.log_softmax(h, 1)
        loss, total_weight = aten.nll_loss_forward(logp, labels, None, 1, -100)
        g = aten.nll_loss_backward(_ONE, logp, labels, None, 1, -100, total_weight)
        g = aten._log_softmax_backward_data(g, logp, 1, logp.dtype)
    else:
        raise ValueError(f"unknown head {head!r}; expected mse, tanh_mse or cross_entropy")
    grads: list[torch.Tensor] = []
    for i in range(len(linear) - 1, -1, -1):
        grads.append(g.sum(0))  # bias: the broadcast reduced, as autograd's sum_to does
        grads.append(g.t().mm(inputs[i]))  # weight: addmm's mat2 (weight.t()) backward, transposed back
        if i > 0:
            g = aten.leaky_relu_backward(g.mm(linear[i].weight), pre[i - 1], slopes[i - 1], False)
    return loss, grads[::-1]
