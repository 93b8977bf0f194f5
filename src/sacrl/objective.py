"""What a run returns to a sweeper that optimises (``hydra/sweeper=optuna``): the mean of
the last ``objective.last`` values of the ``objective.metric`` column of ``metrics.csv``
(for a seed group, ``runtime.seeds_per_process``, each seed's mean, then their mean).

A run that did not finish (failed, diverged, stopped) or whose value is not a finite number
returns None, which Optuna's sweeper records as a failed trial, not as a number.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from omegaconf import DictConfig

from sacrl.metrics import read_metrics

DEFAULT = {"metric": "eval/return_mean", "last": 3}


def value(summary: dict, cfg: DictConfig) -> float | None:
    """The objective of the run that ``summary`` (``run.train``'s, or a grid job's) describes."""
    if summary.get("status") != "done" or not summary.get("run_dir"):
        return None
    spec = {**DEFAULT, **(cfg.get("objective") or {})}
    mean = seeds_mean(Path(summary["run_dir"]), spec["metric"], int(spec["last"]))
    return mean if mean is not None and math.isfinite(mean) else None


def seeds_mean(run_dir: Path, metric: str, last: int) -> float | None:
    """``last_mean`` of the run, or of each seed of a seed group and then their mean."""
    files = sorted(run_dir.glob("seed*/metrics.csv")) if (run_dir / "seed_group.json").exists() \
        else [run_dir / "metrics.csv"]  # fmt: skip
    means = [last_mean(f, metric, last) for f in files]
    if not means or any(m is None for m in means):
        return None
    return sum(means) / len(means)


def last_mean(path: Path, metric: str, last: int) -> float | None:
    """The mean of the column's last ``last`` logged values (fewer if it has fewer)."""
    try:
        logged = [float(r[metric]) for r in read_metrics(path) if r.get(metric)]
    except (OSError, ValueError, csv.Error):
        return None
    tail = logged[-last:]
    return sum(tail) / len(tail) if tail else None
