"""Small-network training without the per-call machinery: the same arithmetic, a fraction of the time.

The networks here are tiny (two hidden layers of 16-64 units, batches of 16-32), so a training step
costs far more in Python and dispatcher overhead than in arithmetic: `torch.optim.Adam.step` alone
spends ~0.2 ms per call in hooks, state bookkeeping and argument checks around ~1 us of work per
tensor. `AdamStep` performs exactly the operations of `torch.optim.Adam` (its default options; the
foreach path, which on the CPU runs the same per-tensor kernels as the single-tensor path) on the
optimiser's own state, and `mlp_forward` calls each layer's ``forward`` without the module-call
hooks. Results, parameters and optimiser state dicts are bit-identical to ``loss.backward();
optimiser.step()`` (tests/test_training.py compares them over thousands of steps), so checkpoints
and stored data do not depend on which of the two ran.
"""

from __future__ import annotations

import torch
from torch import nn

# The options `AdamStep` reproduces; any other setting is refused rather than silently ignored.
_ADAM_DEFAULTS = {"weight_decay": 0, "amsgrad": False, "maximize": False, "capturable": False,
                  "differentiable": False, "fused": None, "decoupled_weight_decay": False}


class AdamStep:
    """One Adam step of ``optimiser`` on a loss: gradients by `torch.autograd.grad`, then Adam's update.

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
        grads = list(torch.autograd.grad(loss, self.params))
        steps, avgs, squares = self._state()
        group = self.group
        lr, eps = group["lr"], group["eps"]
        beta1, beta2 = group["betas"]
        with torch.no_grad():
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
