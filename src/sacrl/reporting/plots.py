"""PNG plots of a report: one line per group (mean over seeds) with its band, and the
performance profile."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sacrl.reporting import stats  # noqa: E402
from sacrl.reporting.runs import Group, Run  # noqa: E402

WALL_POINTS = 60
MAX_POINTS = 200  # a longer union of the seeds' x values goes on an even grid
LABEL_WIDTH = 90  # characters in a legend line
LEGEND_LINE_IN = 0.14  # inches of figure height per legend line
X_LABELS = {
    "frames": "env frames",
    "episodes": "training episodes",
    "wall_s": "wall time (s)",
    "frames_since_switch": "env frames since the switch (without one: since the start)",
}
CAPTION = (
    "Curves: the mean over a group's seeds with its band (the 95% bootstrap interval with "
    "5 or more seeds, the seeds' range with fewer), drawn only where "
    "every seed of the group has data (the x-axis clipped to the shortest seed's range), "
    "so no point is a mean over the longest-running seeds alone."
)


def curve(run: Run, key: str, x: str = "frames") -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of ``key`` over the run's rows that have it (an eval key: its evaluations);
    at a frame evaluated twice (around an env switch) the later value, the one the run
    went on from."""
    points = {}
    for row in run.rows:
        if row.get(key) is not None and row.get(x) is not None:
            points[row["frames"]] = (row[x], row[key])
    xs, ys = zip(*points.values(), strict=True) if points else ((), ())
    return np.asarray(xs, float), np.asarray(ys, float)


def group_band(group: Group, key: str, x: str = "frames"):
    """(grid, mean, low, high) over the group's seeds, or None when no point has them all."""
    curves = [c for c in (curve(r, key, x) for r in group.runs) if c[0].size]
    if not curves:
        return None
    grid = None
    # each seed's points fall at other times (wall time; training episodes ending at
    # other frames): a shared grid, bounded so the band's bootstrap stays quick
    if x == "wall_s" or sum(c[0].size for c in curves) > MAX_POINTS:
        points = WALL_POINTS if x == "wall_s" else MAX_POINTS
        grid = np.linspace(*stats.common_range(curves), points)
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
    """One line per group with its band; False (and no file) when no group has data.
    ``switches``: per group label, where its env switch falls on each x-axis (a dashed line)."""
    bands = [(g, band) for g in groups if (band := group_band(g, key, x)) is not None]
    if not bands:
        return False
    labels = [legend_label(g) for g, _ in bands]
    legend_lines = sum(label.count("\n") + 1 for label in labels)
    # the legend goes below the axes (never over the curves): the figure grows to hold it
    size = (6.4, 3.6 + LEGEND_LINE_IN * legend_lines)
    fig, ax = plt.subplots(figsize=size, dpi=100, layout="constrained")
    for (group, (grid, mean, lo, hi)), label in zip(bands, labels, strict=True):
        line = ax.plot(grid, mean, label=label)[0]
        ax.fill_between(grid, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        at = (switches or {}).get(group.label, {}).get(x)
        if at is not None:
            ax.axvline(at, color=line.get_color(), linestyle="--", linewidth=1)
    log = log_x([grid for _, (grid, *_) in bands])
    if log:
        ax.set_xscale("log")
    ax.set_xlabel(X_LABELS[x] + (" (log scale)" if log else ""))
    ax.set_ylabel(ylabel or key)
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", fontsize=7, frameon=False)
    fig.savefig(path, bbox_inches="tight")  # "tight": nothing drawn is cut at the edge
    plt.close(fig)
    return True


LOG_X_SPAN = 20  # groups whose x-axes end this many times apart share a log-scale axis


def log_x(grids: list[np.ndarray]) -> bool:
    """Whether the curves need a log-scale x-axis: where one group ends 20x or more beyond
    another (SAC's 300k frames beside ES's 25M), a linear axis squeezes the shorter one
    against the left edge. Only where every point is above 0."""
    ends = [float(g.max()) for g in grids if g.size]
    if len(ends) < 2 or min(float(g.min()) for g in grids if g.size) <= 0:
        return False
    return max(ends) >= LOG_X_SPAN * min(ends)


def legend_label(group: Group) -> str:
    """The group's label with its seed count, wrapped: overrides make labels long."""
    return textwrap.fill(f"{group.label} (n={len(group.runs)})", LABEL_WIDTH)


def profile_plot(taus: np.ndarray, lines: dict, xlabel: str, path: Path) -> None:
    """A performance profile: per method the share of runs above each tau, with its
    stratified-bootstrap band where the method has 5 or more runs in every env."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for name, (y, band) in lines.items():
        (line,) = ax.plot(
            taus, y, drawstyle="steps-post", label=textwrap.shorten(name, LABEL_WIDTH)
        )
        if band is not None:
            ax.fill_between(taus, band[0], band[1], step="post", color=line.get_color(), alpha=0.2)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("share of runs with score > tau")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
