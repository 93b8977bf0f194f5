"""Statistics for few seeds, as rliable has them (Agarwal et al. 2021, "Deep RL at the edge
of the statistical precipice"): the interquartile mean (IQM) and the mean of the runs' final
scores with stratified-bootstrap 95% intervals, the probability that one method beats
another, and performance profiles.

The resampling is scipy's ``stats.bootstrap``: given one sample per task (env), it resamples
each independently, which is the stratified bootstrap (runs are resampled within each task,
so every resample keeps each task's run count). rliable itself would bring arch, statsmodels,
pandas and seaborn for these four functions; scipy brings numpy only.

Scores of several envs are put on one scale before they are pooled: each env's scores
min-max normalised over every run of that env in the report (0 = the worst run, 1 = the
best). A single env keeps its raw scores.
"""

from __future__ import annotations

import numpy as np
from scipy import stats as sps

LEVEL = 0.95
RESAMPLES = 2000
MIN_SEEDS = 5  # fewer runs in a task: a bootstrap interval is unreliable (3 runs: 10
# distinct resamples), and the report says so instead of printing it


def iqm(scores: np.ndarray, axis: int = -1) -> np.ndarray:
    """The mean of the middle half: a quarter (rounded down) cut at each end."""
    return sps.trim_mean(scores, 0.25, axis=axis)


def mean(scores: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(scores, axis=axis)


def pooled(statistic):
    """A statistic of the runs of every task pooled (``statistic`` of the concatenation)."""

    def of_tasks(*tasks: np.ndarray, axis: int = -1) -> np.ndarray:
        return statistic(np.concatenate(tasks, axis=axis), axis=axis)

    return of_tasks


def stratified_ci(tasks: list[np.ndarray], statistic, seed: int = 0, resamples: int = RESAMPLES):
    """The percentile 95% interval of ``statistic`` (a function of the tasks' samples, with
    an ``axis`` argument) under the stratified bootstrap; (value, value) where no task has
    two runs, since nothing can be resampled."""
    tasks = [np.asarray(t, dtype=float) for t in tasks]
    value = float(statistic(*tasks, axis=-1))
    if all(t.size < 2 for t in tasks) or np.allclose(np.concatenate(tasks), tasks[0][0]):
        return value, value
    # scipy resamples samples of two or more; a task with one run stays as it is
    varied = [i for i, t in enumerate(tasks) if t.size > 1]

    def with_fixed(*drawn: np.ndarray, axis: int = -1) -> np.ndarray:
        full = list(tasks)
        for i, sample in zip(varied, drawn, strict=True):
            full[i] = sample
        lead = drawn[0].shape[:-1]
        return statistic(*(np.broadcast_to(t, (*lead, t.shape[-1])) for t in full), axis=axis)

    result = sps.bootstrap(
        tuple(tasks[i] for i in varied), with_fixed, n_resamples=resamples, vectorized=True,
        paired=False, axis=-1, confidence_level=LEVEL, method="percentile",
        rng=np.random.default_rng(seed),
    )  # fmt: skip
    low, high = result.confidence_interval
    return float(low), float(high)


def improvement(*pairs: np.ndarray, axis: int = -1) -> np.ndarray:
    """P(X > Y): per task, the share of (x, y) run pairs where X's run scores higher (ties
    count half: the Mann-Whitney U statistic over n m), averaged over the tasks. ``pairs``:
    x of task 1, y of task 1, x of task 2, ..."""
    per_task = []
    for x, y in zip(pairs[::2], pairs[1::2], strict=True):
        diff = np.expand_dims(x, -1) - np.expand_dims(y, -2)
        per_task.append(((diff > 0) + 0.5 * (diff == 0)).mean(axis=(-1, -2)))
    return np.mean(per_task, axis=0)


def profile(tasks: list[np.ndarray], taus: np.ndarray) -> np.ndarray:
    """The performance profile at each tau: the share of runs scoring above tau, averaged
    over the tasks (each task weighs the same, whatever its run count)."""
    return np.mean([(np.expand_dims(t, -1) > taus).mean(axis=-2) for t in tasks], axis=0)


def normalised(by_env: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
    """``{env: {method: scores}}`` with each env's scores min-max normalised over all its
    runs (of every method); one env: unchanged."""
    if len(by_env) < 2:
        return by_env
    out = {}
    for env, methods in by_env.items():
        every = np.concatenate(list(methods.values()))
        low, span = every.min(), np.ptp(every)
        out[env] = {m: (s - low) / span if span > 0 else np.zeros_like(s)
                    for m, s in methods.items()}  # fmt: skip
    return out


def few_seeds(tasks: list[np.ndarray]) -> bool:
    return min(np.asarray(t).size for t in tasks) < MIN_SEEDS
