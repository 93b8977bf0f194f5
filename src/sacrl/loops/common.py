"""What the off-policy and the evolution loop share: counters, the by-count schedule test
and the Evaluator, which owns the evaluation env, its seed, the info keys and ``best.pt``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from sacrl import checkpoint as ckpt
from sacrl.errors import Diverged
from sacrl.evaluation import evaluate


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


class Evaluator:
    """A loop's evaluation at a log point: ``episodes`` deterministic episodes on its own env,
    reseeded with ``seed`` each time (every point sees the same start states, and a resume
    sees them too), a video through the sink, and ``best.pt`` at the best mean return."""

    def __init__(self, env, episodes: int, seed: int, info_keys: Mapping[str, str], ckpt_dir, sink):
        self.env, self.episodes, self.seed = env, episodes, seed
        self.info_keys = dict(info_keys)
        self.best_path = Path(ckpt_dir) / ckpt.BEST
        self.sink = sink
        self.best_return = -float("inf")
        self.last_frames: int | None = None  # when it last evaluated

    def __call__(self, algo, counters: Counters) -> dict[str, float]:
        stats = evaluate(self.env, algo.policy, self.episodes, self.seed, self.info_keys)
        self.last_frames = counters.frames
        self.sink.eval_video(self.env, algo.policy, counters.frames)
        if stats["eval/return_mean"] > self.best_return:
            self.best_return = stats["eval/return_mean"]
            ckpt.save_atomic({"algo": algo.state_dict(), **asdict(counters)}, self.best_path)
        return stats

    def close(self) -> None:
        self.env.close()
