"""The report's "Statistics across seeds and envs" section: IQM and mean of the final
evaluation returns with stratified-bootstrap intervals, the probability of improvement
between methods and a performance profile (``sacrl.reporting.aggregate``).

A method is a group's label without its env (``sac``, ``td3 (algo.lr=0.001)``); its tasks
are the envs it ran on."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from sacrl.reporting import aggregate as agg
from sacrl.reporting.document import Document
from sacrl.reporting.plots import profile_plot
from sacrl.reporting.runs import Group
from sacrl.reporting.tables import final_value

MAX_PAIRS_METHODS = 6  # the improvement table lists every ordered pair of up to this many
PROFILE_POINTS = 60


def scores_by_env(groups: list[Group]) -> dict[str, dict[str, np.ndarray]]:
    """``{env: {method: final evaluation returns of its runs}}``."""
    out: dict[str, dict[str, np.ndarray]] = defaultdict(dict)
    for g in groups:
        env = g.runs[0].env
        method = g.label.replace(f" on {env}", "", 1)
        finals = [v for v in (final_value(r) for r in g.runs) if v is not None]
        if finals:
            out[env][method] = np.asarray(finals, dtype=float)
    return dict(out)


def interval_text(low: float, high: float, few: bool, digits: int = 2) -> str:
    if few:
        return f"not given (< {agg.MIN_SEEDS} runs in an env)"
    return f"[{low:.{digits}f}, {high:.{digits}f}]"


def section(doc: Document, groups: list[Group], out: Path) -> dict:
    by_env = agg.normalised(scores_by_env(groups))
    methods = sorted({m for per in by_env.values() for m in per})
    if not methods:
        return {}
    several = len(by_env) > 1
    doc.heading("Statistics across seeds" + (" and envs" if several else ""))
    scale = ("each env's final returns min-max normalised over every run of that env "
             "(0 the worst run, 1 the best), then pooled" if several
             else "the final evaluation returns")  # fmt: skip
    doc.text(
        f"IQM (the mean of the middle half of the runs) and mean of {scale}, with "
        "stratified-bootstrap 95% intervals (runs resampled within each env; scipy's "
        f"bootstrap, {agg.RESAMPLES} resamples, percentile). With fewer than "
        f"{agg.MIN_SEEDS} runs in an env an interval is unreliable and is not given."
    )
    rows, records = [], []
    for m in methods:
        tasks = [per[m] for per in by_env.values() if m in per]
        few = agg.few_seeds(tasks)
        rec = {"method": m, "runs": int(sum(t.size for t in tasks)), "envs": len(tasks),
               "few_seeds": few}  # fmt: skip
        for name, stat in (("iqm", agg.iqm), ("mean", agg.mean)):
            low, high = agg.stratified_ci(tasks, agg.pooled(stat))
            rec[name] = float(agg.pooled(stat)(*tasks))
            rec[f"{name}_ci"] = None if few else [low, high]
            rec[f"{name}_text"] = interval_text(low, high, few)
        records.append(rec)
        rows.append([m, str(rec["runs"]), str(rec["envs"]), f"{rec['iqm']:.2f}",
                     rec["iqm_text"], f"{rec['mean']:.2f}", rec["mean_text"]])  # fmt: skip
    doc.table(["method", "runs", "envs", "IQM", "IQM 95% CI", "mean", "mean 95% CI"], rows)
    result = {"aggregate": records, "improvement": improvement_rows(doc, by_env, methods)}
    name = "performance_profile.png"
    if profile_figure(by_env, methods, out / name, several):
        doc.image(name, "performance profile: the share of runs scoring above each value")
    return result


def improvement_rows(doc: Document, by_env: dict, methods: list[str]) -> list[dict]:
    """P(X > Y) for each ordered pair of methods that ran on the same envs."""
    if not 2 <= len(methods) <= MAX_PAIRS_METHODS:
        return []
    rows, records = [], []
    for x in methods:
        for y in methods:
            envs = [e for e, per in by_env.items() if x in per and y in per]
            if x == y or not envs:
                continue
            pairs = [a for e in envs for a in (by_env[e][x], by_env[e][y])]
            p = float(agg.improvement(*pairs))
            few = agg.few_seeds(pairs)
            low, high = agg.stratified_ci(pairs, agg.improvement)
            records.append({"x": x, "y": y, "envs": envs, "p": p,
                            "ci": None if few else [low, high]})  # fmt: skip
            rows.append([x, y, str(len(envs)), f"{p:.2f}", interval_text(low, high, few)])
    if rows:
        doc.text(
            "Probability of improvement P(X > Y): in each env the share of (X run, Y run) "
            "pairs where X's final return is higher (ties count half), averaged over the "
            "envs both ran; 0.5 = neither ahead."
        )
        doc.table(["X", "Y", "envs", "P(X > Y)", "95% CI"], rows)
    return records


def profile_figure(by_env: dict, methods: list[str], path: Path, normalised: bool) -> bool:
    every = np.concatenate([s for per in by_env.values() for s in per.values()])
    if every.size < 2 or np.ptp(every) == 0:
        return False
    margin = 0.02 * np.ptp(every)  # the profile from 1 (every run above) to 0
    taus = np.linspace(every.min() - margin, every.max() + margin, PROFILE_POINTS)
    lines = {}
    for m in methods:
        tasks = [per[m] for per in by_env.values() if m in per]
        y = agg.profile(tasks, taus)
        band = None
        if not agg.few_seeds(tasks):
            band = np.array([agg.stratified_ci(tasks, _profile_at(tau), resamples=500)
                             for tau in taus]).T  # fmt: skip
        lines[m] = (y, band)
    xlabel = "normalised score (tau)" if normalised else "final evaluation return (tau)"
    profile_plot(taus, lines, xlabel, path)
    return True


def _profile_at(tau: float):
    def at(*tasks: np.ndarray, axis: int = -1) -> np.ndarray:
        return agg.profile(list(tasks), np.asarray([tau]))[..., 0]

    return at
