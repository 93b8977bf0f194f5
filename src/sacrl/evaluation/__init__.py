"""The deterministic evaluation: how episodes run (``episodes``), the evaluator a loop holds
(``evaluator``), the helper process that steps part of the episodes (``helper``) and the
per-episode env infos (``info``). It imports nothing of ``sacrl.loops``. The command line
that looks at a trained policy is ``sacrl.evaluate``."""

from sacrl.evaluation.episodes import evaluate
from sacrl.evaluation.evaluator import Evaluator
from sacrl.evaluation.info import EpisodeInfo

__all__ = ["EpisodeInfo", "Evaluator", "evaluate"]
