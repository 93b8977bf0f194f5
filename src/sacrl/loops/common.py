"""What the off-policy and the evolution loop share: counters, the by-count schedule test,
the finiteness check and the checkpoint write."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from sacrl import checkpoint as ckpt
from sacrl.errors import Diverged


@dataclass
class Counters:
    frames: int = 0
    episodes: int = 0
    updates: int = 0  # gradient updates, or generations for ES
    wall_s: float = 0.0

    @classmethod
    def restore(cls, saved: Mapping) -> Counters:
        """From a checkpoint's ``counters`` (an off-policy one also holds ``update_credit``,
        which its loop reads itself)."""
        return cls(**{k: saved[k] for k in ("frames", "episodes", "updates", "wall_s")})


def crossed(period: int, before: int, after: int) -> bool:
    """True when the count went past a multiple of ``period`` (0 = never)."""
    return period > 0 and after // period > before // period


def check_finite(values, frames: int, path: str = "") -> None:
    """Raise ``Diverged`` naming the first non-finite number in ``values`` (a dict of
    losses, or a state dict of tensors)."""
    if isinstance(values, torch.Tensor):
        if values.is_floating_point() and not bool(torch.isfinite(values).all()):
            raise Diverged(frames, path or "a value")
    elif isinstance(values, np.ndarray):
        if values.dtype.kind == "f" and not np.isfinite(values).all():
            raise Diverged(frames, path or "a value")
    elif isinstance(values, float):
        if not math.isfinite(values):
            raise Diverged(frames, path)
    elif isinstance(values, Mapping):
        for key, value in values.items():
            check_finite(value, frames, f"{path}.{key}" if path else str(key))
    elif isinstance(values, (list, tuple)):
        for i, value in enumerate(values):
            check_finite(value, frames, f"{path}[{i}]")


def save_checkpoint(state: dict, sink, path: Path, frames: int) -> None:
    """Write a loop's ``state`` with what it records of its folder (``Sink.folder_state``), if
    its networks are finite (a diverged run keeps its last finite checkpoint); ``last.pt``
    keeps its previous version as ``prev.pt``."""
    check_finite(state["algo"], frames)
    state["folder"] = sink.folder_state()
    ckpt.save_atomic(state, path, keep_previous=path.name == ckpt.LAST)
    if path.name == ckpt.LAST and sink.keep_every and frames % sink.keep_every == 0:
        ckpt.keep_copy(path, frames)  # ckpt_keep_every: a branch point (branch=<run>@frames)
