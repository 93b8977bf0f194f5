"""The update step wrapper shared by the algorithms: eager or ``torch.compile``d."""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase


class UpdateStep:
    """Call ``fn(batch)``; with ``compile=True`` the whole step (loss, backward, optimiser,
    target update) is compiled once, which pays on long runs (DESIGN.md: about 1.7x)."""

    def __init__(self, fn: Callable[[TensorDictBase], TensorDictBase], compile: bool = False):
        self.fn = torch.compile(fn, dynamic=False) if compile else fn

    def __call__(self, batch: TensorDictBase) -> TensorDictBase:
        return self.fn(batch)
