"""Statistics over seeds: mean, bootstrap confidence interval, interquartile mean, and
curves of several seeds put on one x-axis."""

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
    v = np.asarray(values, dtype=float)
    lo, hi = bootstrap_ci(v)
    return {
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "iqm": iqm(v),
        "ci_low": lo,
        "ci_high": hi,
        "n": int(v.size),
    }


def on_common_axis(curves: list[tuple[np.ndarray, np.ndarray]], grid: np.ndarray | None = None):
    """Put each seed's curve (x, y) on one grid by linear interpolation, only inside that
    seed's own x-range (no extrapolation). Returns (grid, values [seeds, points] with NaN
    where a seed has no data). The default grid is the union of the seeds' x values."""
    if grid is None:
        grid = np.unique(np.concatenate([x for x, _ in curves]))
    out = np.full((len(curves), grid.size), np.nan)
    for i, (x, y) in enumerate(curves):
        inside = (grid >= x.min()) & (grid <= x.max())
        out[i, inside] = np.interp(grid[inside], x, y)
    return grid, out


def band(values: np.ndarray):
    """Mean and 95% bootstrap interval at each point over the seeds with data there."""
    mean, lo, hi = (np.full(values.shape[1], np.nan) for _ in range(3))
    for j in range(values.shape[1]):
        col = values[:, j][~np.isnan(values[:, j])]
        if col.size:
            mean[j] = col.mean()
            lo[j], hi[j] = bootstrap_ci(col, samples=1000)
    return mean, lo, hi
