"""The report's tables: final return over seeds, the env's own evaluation keys, switches."""

from __future__ import annotations

import statistics

import numpy as np

from sacrl.reporting import stats
from sacrl.reporting.plots import curve
from sacrl.reporting.runs import RETURN, Group, Run
from sacrl.reporting.switch import RECOVERED, SINCE, Switch, find_switch

SINCE_POINTS = 5  # columns of the equal-frames table
SINCE_WINDOWS = 3  # columns of the window-means table
EQUAL_POINTS = 5  # columns of the across-groups tables (equal frames, equal wall time)

LOWER_IS_BETTER = ("distance", "error", "loss", "cost")
BEST_RULE = (
    "best eval: the lowest value of any seed's evaluations for keys whose name contains "
    + " or ".join(LOWER_IS_BETTER)
    + ", the highest for every other key."
)


def lower_is_better(key: str) -> bool:
    """An env key named for something to shrink (a distance to the goal, an error, a loss,
    a cost): its best evaluation is its lowest. Every other key's best is its highest."""
    return any(word in key for word in LOWER_IS_BETTER)


def _fmt(value, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def final_value(run: Run, key: str = RETURN) -> float | None:
    values = [r[key] for r in run.evals if r.get(key) is not None]
    return values[-1] if values else None


def final_table(groups: list[Group]) -> tuple[list[str], list[list[str]], list[dict]]:
    head = ["group", "mean", "std", "IQM", "interval", "seeds", "frames"]
    rows, records = [], []
    for g in groups:
        s = stats.summary([final_value(r) for r in g.runs])
        frames = sorted({int(r.evals[-1]["frames"]) for r in g.runs})
        rows.append(
            [
                g.label,
                _fmt(s["mean"]),
                _fmt(s["std"]),
                _fmt(s["iqm"]),
                ("range " if s["interval"] == "range" else "95% CI ")
                + f"[{s['ci_low']:.2f}, {s['ci_high']:.2f}]",
                str(s["n"]),
                "/".join(str(f) for f in frames),
            ]
        )
        records.append(
            {
                "group": g.label,
                **s,
                "frames": frames,
                "seeds": g.seeds,
                "runs": [str(r.path) for r in g.runs],
            }
        )
    return head, rows, records


def extra_table(groups: list[Group]) -> tuple[list[str], list[list[str]]] | None:
    keys = []
    for g in groups:
        for r in g.runs:
            keys += [k for k in r.extra_eval_keys() if k not in keys]
    if not keys:
        return None
    head = ["group"] + [f"{k} (final)" for k in keys]
    head += [f"{k} (best eval: {'lowest' if lower_is_better(k) else 'highest'})" for k in keys]
    rows = []
    for g in groups:
        finals, bests = [], []
        for k in keys:
            last = [v for v in (final_value(r, k) for r in g.runs) if v is not None]
            every = [row[k] for r in g.runs for row in r.evals if row.get(k) is not None]
            finals.append(_fmt(statistics.mean(last)) if last else "-")
            best = min if lower_is_better(k) else max
            bests.append(_fmt(best(every)) if every else "-")
        rows.append([g.label, *finals, *bests])
    return head, rows


def switch_table(groups: list[Group]):
    head = [
        "group",
        "seed",
        "switch at frame",
        "return before",
        "return after",
        "drop",
        f"frames to {RECOVERED:.0%} of before",
    ]
    rows, marks = [], {}
    for g in groups:
        found = [(r, find_switch(r)) for r in g.runs]
        found = [(r, s) for r, s in found if s is not None]
        if found:
            marks[g.label] = switch_marks([s for _, s in found])
        for r, s in found:
            rec = "not recovered" if s.recovery_frames is None else str(s.recovery_frames)
            rows.append(
                [
                    g.label,
                    str(r.seed),
                    str(s.frames),
                    _fmt(s.before),
                    _fmt(s.after),
                    _fmt(s.drop),
                    rec,
                ]
            )
    return (head, rows, marks) if rows else (None, None, marks)


def switch_marks(found: list[Switch]) -> dict[str, float]:
    """Where a group's switch falls on each x-axis: the median over its seeds."""
    marks = {"frames": statistics.median(s.frames for s in found)}
    episodes = [s.episodes for s in found if s.episodes is not None]
    if episodes:
        marks["episodes"] = statistics.median(episodes)
    return marks


def _since_curves(groups: list[Group]) -> dict[str, list]:
    """Each group's seeds' evaluation return against frames since the switch."""
    curves = {
        g.label: [c for r in g.runs if (c := curve(r, RETURN, SINCE))[0].size] for g in groups
    }
    return {label: cs for label, cs in curves.items() if cs}


def since_switch_table(groups: list[Group]):
    """Each group's evaluation return at the same frames since the switch (a run that never
    switched: since its start), mean and 95% interval over its seeds, at ``SINCE_POINTS``
    evaluation points spread over the range every run has. None without such runs."""
    curves = _since_curves(groups)
    every = [c for cs in curves.values() for c in cs]
    if not every:
        return None
    lo, hi = stats.common_range(every)
    spacing = _spacing(every)
    points = sorted({spacing * round(p / spacing) for p in np.linspace(lo, hi, SINCE_POINTS)})
    points = [p for p in points if lo <= p <= hi]
    head = ["group", *(f"{p:.0f} frames since" for p in points)]
    rows, records = [], []
    for label, cs in curves.items():
        cells = []
        for p in points:
            s = stats.summary([float(np.interp(p, x, y)) for x, y in cs])
            cells.append(stats.cell(s))
            records.append({"group": label, "frames_since_switch": p, **s})
        rows.append([label, *cells])
    return head, rows, records


def since_window_table(groups: list[Group]):
    """Each group's mean evaluation return over ``SINCE_WINDOWS`` equal windows of frames
    since the switch, (0, h/3], (h/3, 2h/3], (2h/3, h] for h the last such frame every run
    has: each seed's mean over its evaluations in a window, then the mean and 95% interval
    over seeds. Steadier than single evaluations (``since_switch_table``); the evaluation
    right at the switch (0 frames since) is in none. A window where a seed has no
    evaluation is "-" for its group. None without such runs."""
    curves = _since_curves(groups)
    every = [c for cs in curves.values() for c in cs]
    if not every:
        return None
    edges = np.linspace(0.0, stats.common_range(every)[1], SINCE_WINDOWS + 1)
    windows = list(zip(edges[:-1], edges[1:], strict=True))
    head = ["group", *(f"({a:.0f}, {b:.0f}] frames since" for a, b in windows)]
    rows, records = [], []
    for label, cs in curves.items():
        cells = []
        for a, b in windows:
            per_seed = [y[(x > a) & (x <= b)] for x, y in cs]
            if any(v.size == 0 for v in per_seed):
                cells.append("-")
                continue
            means = [float(v.mean()) for v in per_seed]
            s = stats.summary(means)
            cells.append(stats.cell(s))
            records.append({"group": label, "window": [float(a), float(b)],
                            "seed_means": means, **s})  # fmt: skip
        rows.append([label, *cells])
    return head, rows, records


def equal_x_table(groups: list[Group], key: str, x: str):
    """The groups side by side at the same ``x`` (frames, wall time): at ``EQUAL_POINTS``
    points spread over the range every seed of every group has, each seed's latest value of
    ``key`` at or before the point (what that run had by then), then the mean and 95%
    interval over the group's seeds. Frames are rounded to the evaluation spacing, wall
    time to whole seconds (minutes past 10 minutes). None with fewer than two groups or
    no shared range (a group whose first evaluation comes after another group's last)."""
    curves = {}
    for g in groups:
        cs = [_sorted(c) for r in g.runs if (c := curve(r, key, x))[0].size]
        if cs:
            curves[g.label] = cs
    every = [c for cs in curves.values() for c in cs]
    if len(curves) < 2:
        return None
    lo, hi = stats.common_range(every)
    if not lo < hi:
        return None
    minutes = x == "wall_s" and hi >= 600  # long runs: wall time in whole minutes
    step = (60.0 if minutes else 1.0) if x == "wall_s" else _spacing(every)
    rounded = (step * round(p / step) for p in np.linspace(lo, hi, EQUAL_POINTS))
    points = sorted({min(max(p, lo), hi) for p in rounded})  # rounding stays in the range
    unit = ("min" if minutes else "s") if x == "wall_s" else x
    head = ["group", *(f"{p / (60 if minutes else 1):.0f} {unit}" for p in points)]
    rows, records = [], []
    for label, cs in curves.items():
        cells = []
        for p in points:
            s = stats.summary([float(y[np.searchsorted(xs, p, side="right") - 1]) for xs, y in cs])
            cells.append(stats.cell(s))
            records.append({"group": label, "key": key, "x": x, "at": p, **s})
        rows.append([label, *cells])
    return head, rows, records


def _sorted(c: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(c[0], kind="stable")
    return c[0][order], c[1][order]


def _spacing(curves) -> float:
    """The median gap between consecutive points of the curves (the evaluation spacing)."""
    gaps = [np.diff(x) for x, _ in curves if x.size > 1]
    return float(np.median(np.concatenate(gaps))) if gaps else 1.0
