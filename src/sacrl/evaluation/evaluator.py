"""A loop's evaluation: the env, its seed, the info keys, ``best.pt``, the videos, and where
the episodes run (in this process, or half of them in the helper process)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path

from sacrl import checkpoint as ckpt
from sacrl.evaluation import helper as helpers
from sacrl.evaluation.episodes import copy_bytes, evaluate
from sacrl.fits import check_env_copies


class Evaluator:
    """``episodes`` deterministic episodes on its own env, reseeded with ``seed`` each time
    (every evaluation sees the same start states, and a resume sees them too), a video
    through the sink, and ``best.pt`` at the best mean return.

    ``helper``: ``runtime.eval_helper`` (``auto``, true or false): whether half of each
    evaluation's episodes run in the process's helper (``helper.py``; the same numbers). The
    evaluator takes the helper when it is made and gives it back on ``close``."""

    def __init__(self, env, episodes: int, seed: int, info_keys: Mapping[str, str], ckpt_dir,
                 sink, helper: bool | str = False):  # fmt: skip
        if episodes > 1:
            check_env_copies(episodes, copy_bytes(env))  # one line, not an allocation failure
        self.env, self.episodes, self.seed = env, episodes, seed
        self.info_keys = dict(info_keys)
        self.best_path = Path(ckpt_dir) / ckpt.BEST
        self.sink = sink
        self.best_return = -float("inf")
        self.last_frames: int | None = None  # when it last evaluated
        self.helper = helpers.acquire() if helpers.wanted(helper, env, episodes) else None

    def __call__(self, algo, counters) -> dict[str, float]:
        """Evaluate ``algo.policy`` at ``counters`` (the loop's ``Counters``)."""
        return self.run(algo.policy, counters, algo.state_dict)

    def run(self, policy, counters, algo_state) -> dict[str, float]:
        """``algo_state()``: what ``best.pt`` holds when this evaluation is the best."""
        stats = evaluate(self.env, policy, self.episodes, self.seed, self.info_keys, self.helper)
        self.last_frames = counters.frames
        self.sink.eval_video(self.env, policy, counters.frames)
        if stats["eval/return_mean"] > self.best_return:
            self.best_return = stats["eval/return_mean"]
            ckpt.save_atomic({"algo": algo_state(), **asdict(counters)}, self.best_path)
        return stats

    def close(self) -> None:
        self.env.close()
        if self.helper is not None:
            helpers.release()
            self.helper = None
