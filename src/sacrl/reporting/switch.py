"""Env switches during training (a leg disabled mid-run): when, how far the return
dropped, and how many frames it took to get back to 90% of the pre-switch return."""

from __future__ import annotations

from dataclasses import dataclass

from sacrl.reporting.runs import RETURN, Run

SWITCH_COLUMN = "working_legs"
RECOVERED = 0.9  # of the pre-switch return


@dataclass
class Switch:
    frames: int
    before: float  # the evaluation right before the switch
    after: float  # the evaluation right after it
    recovery_frames: int | None  # None: not back to 90% within the run
    episodes: int | None = None  # training episodes finished at the switch

    @property
    def drop(self) -> float:
        return self.before - self.after


def threshold(before: float) -> float:
    """90% of the pre-switch return; for a negative return, 10% worse than it."""
    return before - (1.0 - RECOVERED) * abs(before)


def find_switch(run: Run) -> Switch | None:
    """The first drop of ``working_legs`` in the run's rows, with the evaluations the loop
    made right before (old value) and right after (new value) it."""
    rows = [r for r in run.rows if r.get(SWITCH_COLUMN) is not None]
    pairs = zip(rows, rows[1:], strict=False)
    change = next(((a, b) for a, b in pairs if b[SWITCH_COLUMN] < a[SWITCH_COLUMN]), None)
    if change is None:
        return None
    old, new = change[0][SWITCH_COLUMN], change[1][SWITCH_COLUMN]
    at = int(change[1]["frames"])
    evals = [r for r in run.evals if r.get(SWITCH_COLUMN) is not None]
    before = [r for r in evals if r["frames"] <= at and r[SWITCH_COLUMN] == old]
    after = [r for r in evals if r["frames"] >= at and r[SWITCH_COLUMN] == new]
    if not before or not after:
        return None
    pre, post = before[-1][RETURN], after[0][RETURN]
    back = next((r for r in after if r[RETURN] >= threshold(pre)), None)
    episodes = change[1].get("episodes")
    recovery = None if back is None else int(back["frames"]) - at
    return Switch(at, pre, post, recovery, None if episodes is None else int(episodes))
