"""What the off-policy and the evolution loop share: counters, the by-count schedule test,
the Evaluator, which owns the evaluation env, its seed, the info keys and ``best.pt``, and
``die_with_parent`` for their worker processes."""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import signal
import threading
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from sacrl import checkpoint as ckpt
from sacrl.errors import Diverged
from sacrl.evaluation import evaluate

PR_SET_PDEATHSIG = 1  # linux/prctl.h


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
    sees them too), a video through the sink, and ``best.pt`` at the best mean return.

    ``start`` is how the off-policy loop asks: it returns a handle whose ``result()`` are the
    statistics; here they are ready at once (``EvalProcess`` answers from another process).
    ``helper``: a process that steps part of the episodes meanwhile (``eval_split``)."""

    def __init__(self, env, episodes: int, seed: int, info_keys: Mapping[str, str], ckpt_dir, sink,
                 helper=None):  # fmt: skip
        self.env, self.episodes, self.seed, self.helper = env, episodes, seed, helper
        self.info_keys = dict(info_keys)
        self.best_path = Path(ckpt_dir) / ckpt.BEST
        self.sink = sink
        self.best_return = -float("inf")
        self.last_frames: int | None = None  # when it last evaluated

    def __call__(self, algo, counters: Counters) -> dict[str, float]:
        return self.run(algo.policy, counters, algo.state_dict)

    def start(self, algo, counters: Counters) -> Ready:
        return Ready(self(algo, counters))

    def run(self, policy, counters: Counters, algo_state) -> dict[str, float]:
        """``algo_state()``: what ``best.pt`` holds when this evaluation is the best."""
        stats = evaluate(self.env, policy, self.episodes, self.seed, self.info_keys, self.helper)
        self.last_frames = counters.frames
        self.sink.eval_video(self.env, policy, counters.frames)
        if stats["eval/return_mean"] > self.best_return:
            self.best_return = stats["eval/return_mean"]
            ckpt.save_atomic({"algo": algo_state(), **asdict(counters)}, self.best_path)
        return stats

    def close(self) -> None:
        self.env.close()  # the helper is its loop's (one for every seed's evaluator)


@dataclass
class Ready:
    """An evaluation's statistics, there already."""

    stats: dict[str, float]

    def done(self) -> bool:
        return True

    def result(self) -> dict[str, float]:
        return self.stats


def die_with_parent(parent_pid: int) -> None:
    """End this worker when its parent dies, however it dies (kill -9 included): a forked
    worker holds both ends of its pipe, so it would wait for work forever. Linux: the kernel
    sends SIGKILL (prctl PR_SET_PDEATHSIG); elsewhere a thread watches the parent's pid."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL) != 0:
            raise OSError(ctypes.get_errno(), "prctl")
    except (OSError, AttributeError):
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    if os.getppid() != parent_pid:  # it died before the signal was armed
        os._exit(1)


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(1.0)
    os._exit(1)
