"""Small-network training without the per-call machinery: torch's own arithmetic, a fraction of the time.

The networks here are tiny (two hidden layers of 16-64 units, batches of 16-32), so a training step
costs far more in Python, dispatcher and autograd-engine overhead than in arithmetic:
``loss.backward(); optimiser.step()`` spends ~0.4 ms per step around a few microseconds of work.

- `AdamStep` performs exactly the operations of `torch.optim.Adam` with its default options and
  ``fused=True`` (`adam` makes one): one kernel over every parameter, where the default (foreach)
  path runs eight, on the optimiser's own state.
- `mlp_gradients` computes a plain MLP's loss and parameter gradients with the very backward kernels
  autograd would call, in the order it calls them (``mse_loss_backward``, ``leaky_relu_backward``,
  ``tanh_backward``, ``nll_loss_backward``, ``_log_softmax_backward_data``, and for each linear layer
  the ``mm`` layouts of autograd's addmm backward).
- `mlp_forward` calls each layer's ``forward`` without the module-call hooks.

Parameters, gradients and optimiser state dicts are bit-identical to autograd + `adam`'s optimiser
(tests/test_training.py compares them over thousands of steps of each model), so checkpoints and
stored data do not depend on which of the two ran.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import torch
import torch.nn.functional as F
from torch import nn

aten = torch.ops.aten

# The options `AdamStep` reproduces; any other setting is refused rather than silently ignored.
_ADAM_OPTIONS = {"weight_decay": 0, "amsgrad": False, "maximize": False, "capturable": False,
                 "differentiable": False, "fused": True, "decoupled_weight_decay": False}
_ONE = torch.ones(())  # autograd's seed gradient of a scalar loss


def adam(params: Iterable[torch.Tensor], lr: float) -> torch.optim.Adam:
    """The optimiser every model here trains with: Adam's defaults, fused (one CPU kernel per step;
    ~35 us for a policy's six tensors where the foreach path takes ~190 us)."""
    return torch.optim.Adam(params, lr=lr, fused=True)


class AdamStep:
    """One Adam step of ``optimiser``: `apply` given the gradients, or call it with a loss (autograd).

    Bit-identical to ``optimiser.zero_grad(); loss.backward(); optimiser.step()`` for an optimiser made
    by `adam` (one parameter group, default options, fused, float learning rate and betas), on the CPU.
    Parameters' ``.grad`` are left untouched (they are never read: the optimiser is only stepped
    through here). A state dict loaded into the optimiser (a checkpoint) is stepped the same way,
    whichever Adam path wrote it.
    """

    def __init__(self, optimiser: torch.optim.Adam) -> None:
        if len(optimiser.param_groups) != 1:
            raise ValueError("AdamStep needs an optimiser with exactly one parameter group")
        group = optimiser.param_groups[0]
        odd = {k: group.get(k) for k, v in _ADAM_OPTIONS.items() if group.get(k, v) != v}
        if odd or not isinstance(group["lr"], float):
            raise ValueError("AdamStep reproduces Adam's default options with fused=True (tips.training.adam) "
                             f"only; this optimiser has {odd or group}")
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
        self._update(*self._state(), list(grads))

    def stepper(self) -> Callable[[list[torch.Tensor]], None]:
        """`apply` with the optimiser's state looked up once: for a loop of steps in which nothing else
        touches the optimiser (loading a state dict replaces the tensors it holds). Call it without
        autograd recording (``torch.no_grad``)."""
        state = self._state()
        return lambda grads: self._update(*state, grads)

    def _update(self, steps: list[torch.Tensor], avgs: list[torch.Tensor], squares: list[torch.Tensor],
                grads: list[torch.Tensor]) -> None:
        """The update on state already looked up (what `torch.optim.adam._fused_adam` does on the CPU)."""
        group = self.group
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(self.params, grads, avgs, squares, [], steps, amsgrad=False, lr=group["lr"],
                           beta1=beta1, beta2=beta2, weight_decay=0.0, eps=group["eps"], maximize=False,
                           grad_scale=None, found_inf=None)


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


# The functions behind F.linear, F.leaky_relu and F.mse_loss (mean), and the resolved backward overloads:
# the same kernels without the Python wrappers' argument handling.
_linear = torch._C._nn.linear
_leaky_relu = torch._C._nn.leaky_relu
_mse_mean = torch._C._nn.mse_loss
_MEAN = 1
_mse_backward = aten.mse_loss_backward.default
_leaky_relu_backward = aten.leaky_relu_backward.default


def _forward(weights: list[torch.Tensor], biases: list[torch.Tensor], slopes: list[float], x: torch.Tensor
             ) -> tuple[torch.Tensor, list[torch.Tensor], list[torch.Tensor]]:
    """The output, each layer's input and each hidden layer's pre-activation."""
    inputs, pre = [x], []
    h = x
    last = len(weights) - 1
    for i in range(last + 1):
        h = _linear(h, weights[i], biases[i])
        if i < last:
            pre.append(h)
            h = _leaky_relu(h, slopes[i])
            inputs.append(h)
    return h, inputs, pre


def _backward(weights: list[torch.Tensor], slopes: list[float], inputs: list[torch.Tensor],
              pre: list[torch.Tensor], g: torch.Tensor) -> list[torch.Tensor]:
    """The parameters' gradients (in ``net.parameters()`` order) from the output's gradient ``g``."""
    grads: list[torch.Tensor] = []
    for i in range(len(weights) - 1, -1, -1):
        grads.append(g.sum(0))  # bias: the broadcast reduced, as autograd's sum_to does
        grads.append(g.t().mm(inputs[i]))  # weight: addmm's mat2 (weight.t()) backward, transposed back
        if i > 0:
            g = _leaky_relu_backward(g.mm(weights[i]), pre[i - 1], slopes[i - 1], False)
    return grads[::-1]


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
    weights = [layer.weight for layer in linear]
    h, inputs, pre = _forward(weights, [layer.bias for layer in linear], slopes, x)
    if head == "mse":
        loss = _mse_mean(h, target, _MEAN)
        g = _mse_backward(_ONE, h, target, _MEAN)
    elif head == "tanh_mse":
        squashed = torch.tanh(h)
        out = centre + half_range * squashed
        loss = _mse_mean(out, target, _MEAN)
        g = _mse_backward(_ONE, out, target, _MEAN)
        g = aten.tanh_backward(g * half_range, squashed)
    elif head == "cross_entropy":
        labels = target.long()
        logp = F.log_softmax(h, 1)
        loss, total_weight = aten.nll_loss_forward(logp, labels, None, 1, -100)
        g = aten.nll_loss_backward(_ONE, logp, labels, None, 1, -100, total_weight)
        g = aten._log_softmax_backward_data(g, logp, 1, logp.dtype)
    else:
        raise ValueError(f"unknown head {head!r}; expected mse, tanh_mse or cross_entropy")
    return loss, _backward(weights, slopes, inputs, pre, g)


@torch.no_grad()
def train_mse(net: nn.Sequential, adam: AdamStep, inputs: torch.Tensor, targets: torch.Tensor,
              batches: Iterable[torch.Tensor]) -> torch.Tensor:
    """One Adam step of ``net`` on the mean squared error per batch of row indices into ``inputs`` and
    ``targets``; returns the last loss (NaN for no batch).

    Each step is exactly ``adam.apply(mlp_gradients(net, inputs[idx], "mse", targets[idx])[1])``, with
    the layers and the optimiser's state looked up once for the whole loop. ``batches`` may be a
    generator: it is drawn one batch per step, so whatever it draws from is consumed in step order.
    """
    linear, slopes = _layers(net)
    weights, biases = [layer.weight for layer in linear], [layer.bias for layer in linear]
    step = adam.stepper()
    loss = torch.tensor(float("nan"))
    for idx in batches:
        x, y = inputs[idx], targets[idx]
        h, layer_inputs, pre = _forward(weights, biases, slopes, x)
        loss = _mse_mean(h, y, _MEAN)
        step(_backward(weights, slopes, layer_inputs, pre, _mse_backward(_ONE, h, y, _MEAN)))
    return loss
