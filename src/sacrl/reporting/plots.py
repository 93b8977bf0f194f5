"""PNG plots of a report: one line per group (mean over seeds) with its 95% band."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sacrl.reporting import stats  # noqa: E402
from sacrl.reporting.runs import Group, Run  # noqa: E402

WALL_POINTS = 60
CAPTION = (
    "Curves: the mean over a group's seeds with its 95% bootstrap band, drawn only where "
    "every seed of the group has data (the x-axis clipped to the shortest seed's range), "
    "so no point is a mean over the longest-running seeds alone."
)


def eval_curve(run: Run, key: str, x: str = "frames") -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of ``key`` over the run's evaluations; at a frame evaluated twice (around an
    env switch) the later value, the one the run went on from."""
    points = {}
    for row in run.evals:
        if row.get(key) is not None:
            points[row["frames"]] = (row[x], row[key])
    xs, ys = zip(*points.values(), strict=True) if points else ((), ())
    return np.asarray(xs, float), np.asarray(ys, float)


def group_band(group: Group, key: str, x: str = "frames"):
    curves = [c for c in (eval_curve(r, key, x) for r in group.runs) if c[0].size]
    if not curves:
        return None
    grid = None
    if x == "wall_s":  # each seed's evaluations fall at other times: a shared time grid
        grid = np.linspace(*stats.common_range(curves), WALL_POINTS)
    grid, values = stats.on_common_axis(curves, grid)
    return (grid, *stats.band(values)) if grid.size else None


def plot(
    groups: list[Group],
    key: str,
    x: str,
    path: Path,
    switches: dict | None = None,
    ylabel: str | None = None,
) -> bool:
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    drawn = False
    for group in groups:
        got = group_band(group, key, x)
        if got is None:
            continue
        grid, mean, lo, hi = got
        line = ax.plot(grid, mean, label=f"{group.label} (n={len(group.runs)})")[0]
        ax.fill_between(grid, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        at = (switches or {}).get(group.label)
        if at is not None and x == "frames":
            ax.axvline(at, color=line.get_color(), linestyle="--", linewidth=1)
        drawn = True
    if not drawn:
        plt.close(fig)
        return False
    ax.set_xlabel({"frames": "env frames", "wall_s": "wall time (s)"}[x])
    ax.set_ylabel(ylabel or key)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True
