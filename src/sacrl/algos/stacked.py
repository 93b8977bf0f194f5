"""N independent MLPs evaluated as one batched matmul per layer (``baddbmm``).

Twin Q networks (and their targets) become one stack, so a SAC update is a handful of
large kernels instead of many small ones; TorchRL's ``SACLoss`` gets the same effect with
``vmap`` at a higher Python cost. Weights are stored [n, out, in], as ``nn.Linear`` stores
them: MKL's batched matmul with the transposed view is about twice as fast for the narrow
output layer (256 -> 1) as with an [n, in, out] tensor, and no slower for the others
(``bench/results/update_rate.md``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn


class StackedMLP(nn.Module):
    """``n`` ReLU MLPs with the same shape; input [n, B, in] (or [B, in], shared)."""

    def __init__(
        self, n: int, in_features: int, out_features: int, hidden: Sequence[int], device=None
    ):
        super().__init__()
        sizes = [in_features, *hidden, out_features]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
            bound = 1 / math.sqrt(fan_in)  # nn.Linear's default initialisation
            w = torch.empty(n, fan_out, fan_in, device=device).uniform_(-bound, bound)
            b = torch.empty(n, 1, fan_out, device=device).uniform_(-bound, bound)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(b))
        self.n = n

    def layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight [n, out, in], bias [n, 1, out]) per layer."""
        return list(zip(self.weights, self.biases, strict=True))

    @staticmethod
    def apply_layers(layers, x: torch.Tensor) -> torch.Tensor:
        """Under a bf16 autocast (``precision=bf16``) the hidden layers run in bf16 and the
        output layer in fp32, so values such as Q keep fp32 resolution."""
        *hidden, (w_out, b_out) = layers
        for w, b in hidden:
            x = torch.relu(torch.baddbmm(b, x, w.transpose(1, 2)))
        if not torch.is_autocast_enabled(x.device.type):  # fp32: no context to enter
            return torch.baddbmm(b_out, x, w_out.transpose(1, 2))
        with torch.autocast(x.device.type, enabled=False):
            return torch.baddbmm(b_out, x.float(), w_out.transpose(1, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() == 2:
            x = x.unsqueeze(0).repeat(self.n, 1, 1)
        return self.apply_layers(self.layers(), x)
