"""Statistics over seeds: mean, bootstrap confidence interval, interquartile mean, and
curves of several seeds put on one x-axis.

With fewer than ``IQM_MIN_SEEDS`` seeds a bootstrap interval is unreliable (3 seeds have 10
distinct resamples, and the interval shrinks toward the seeds' range): the summaries give
the seeds' range instead, marked ``interval: range``, and the report says which it shows."""

from __future__ import annotations

import numpy as np

BOOTSTRAP_SAMPLES = 5000
IQM_MIN_SEEDS = 5


def bootstrap_ci(values, level: float = 0.95, samples: int = BOOTSTRAP_SAMPLES, seed: int = 0):
    """Percentile bootstrap interval of the mean over seeds (resampling seeds with
    replacement). One value gives a zero-width interval. Seeded: the same runs always give
    the same report."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return float(v[0]), float(v[0])
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, size=(samples, v.size))].mean(axis=1)
    alpha = (1.0 - level) / 2
    lo, hi = np.quantile(means, [alpha, 1 - alpha])
    return float(lo), float(hi)


def iqm(values) -> float | None:
    """Interquartile mean: the mean of the middle half of the sorted values (a quarter,
    rounded down, dropped at each end); None with fewer than 5 values."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size < IQM_MIN_SEEDS:
        return None
    cut = v.size // 4
    return float(v[cut : v.size - cut].mean())


def summary(values) -> dict:
    """Mean, std, IQM and an interval: the 95% bootstrap interval with 5 or more seeds,
    the seeds' range (min, max) with fewer (``interval`` says which)."""
    v = np.asarray(values, dtype=float)
    few = v.size < IQM_MIN_SEEDS
    lo, hi = (float(v.min()), float(v.max())) if few else bootstrap_ci(v)
    return {
        "interval": "range" if few else "95% CI",
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "iqm": iqm(v),
        "ci_low": lo,
        "ci_high": hi,
        "n": int(v.size),
    }


def common_range(curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[float, float]:
    """The x-range every seed has data in: from the latest first point to the earliest
    last point. Past it a mean would be over the seeds that ran longest only."""
    return max(float(x.min()) for x, _ in curves), min(float(x.max()) for x, _ in curves)


def on_common_axis(curves: list[tuple[np.ndarray, np.ndarray]], grid: np.ndarray | None = None):
    """Put each seed's curve (x, y) on one grid by linear interpolation, the grid clipped to
    the range every seed has data in (no extrapolation, no point missing a seed). Returns
    (grid, values [seeds, points]). The default grid is the union of the seeds' x values."""
    if grid is None:
        grid = np.unique(np.concatenate([x for x, _ in curves]))
    lo, hi = common_range(curves)
    grid = grid[(grid >= lo) & (grid <= hi)]
    return grid, np.stack([np.interp(grid, x, y) for x, y in curves])


def band(values: np.ndarray):
    """Mean and interval at each point over the seeds with data there: the 95% bootstrap
    interval with 5 or more seeds, their range with fewer."""
    mean, lo, hi = (np.full(values.shape[1], np.nan) for _ in range(3))
    for j in range(values.shape[1]):
        col = values[:, j][~np.isnan(values[:, j])]
        if col.size:
            mean[j] = col.mean()
            few = col.size < IQM_MIN_SEEDS
            lo[j], hi[j] = (col.min(), col.max()) if few else bootstrap_ci(col, samples=1000)
    return mean, lo, hi


def cell(s: dict, digits: int = 1) -> str:
    """``mean [low, high] (n=k)``; with fewer than 5 seeds ``mean, range [min, max] (n=k)``."""
    span = f"[{s['ci_low']:.{digits}f}, {s['ci_high']:.{digits}f}]"
    if s["interval"] == "range":
        return f"{s['mean']:.{digits}f}, range {span} (n={s['n']})"
    return f"{s['mean']:.{digits}f} {span} (n={s['n']})"


INTERVAL_RULE = (
    "Intervals: the 95% bootstrap interval over seeds with 5 or more seeds; with fewer, a "
    "bootstrap interval is unreliable (3 seeds have 10 distinct resamples), so the cell "
    "gives the seeds' range instead, marked 'range'."
)
