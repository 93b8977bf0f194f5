"""What the off-policy and the evolution loop share: counters, the by-count schedule test
and the Evaluator, which owns the evaluation env, its seed, the info keys and ``best.pt``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

from sacrl import checkpoint as ckpt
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

    def __call__(self, algo, counters: Counters) -> dict[str, float]:
        stats = evaluate(self.env, algo.policy, self.episodes, self.seed, self.info_keys)
        self.sink.eval_video(self.env, algo.policy, counters.frames)
        if stats["eval/return_mean"] > self.best_return:
            self.best_return = stats["eval/return_mean"]
            ckpt.save_atomic({"algo": algo.state_dict(), **asdict(counters)}, self.best_path)
        return stats

    def close(self) -> None:
        self.env.close()
