"""Env switches during training (a leg disabled mid-run): when, how far the return
dropped, how many frames it took to get back to 90% of the pre-switch return, and each
run's frames since its switch, to set a switched run beside one that started in the
switched configuration (report 001: pretrained against scratch at equal 3-leg frames)."""

from __future__ import annotations

from dataclasses import dataclass

from sacrl.reporting.runs import RETURN, Run

SWITCH_COLUMN = "working_legs"
RECOVERED = 0.9  # of the pre-switch return
SINCE = "frames_since_switch"  # a derived x-axis (mark_since_switch), not a metrics column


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


def change_rows(run: Run) -> tuple[int, int] | None:
    """Indices in ``run.rows`` of the rows either side of the first drop of
    ``working_legs`` (the last row with the old value, the first with the new one)."""
    rows = [i for i, r in enumerate(run.rows) if r.get(SWITCH_COLUMN) is not None]
    col = [run.rows[i][SWITCH_COLUMN] for i in rows]
    return next(((rows[j], rows[j + 1]) for j in range(len(rows) - 1) if col[j + 1] < col[j]), None)


def find_switch(run: Run) -> Switch | None:
    """The first drop of ``working_legs`` in the run's rows, with the evaluations the loop
    made right before (old value) and right after (new value) it."""
    change = change_rows(run)
    if change is None:
        return None
    a, b = run.rows[change[0]], run.rows[change[1]]
    old, new = a[SWITCH_COLUMN], b[SWITCH_COLUMN]
    at = int(b["frames"])
    evals = [r for r in run.evals if r.get(SWITCH_COLUMN) is not None]
    before = [r for r in evals if r["frames"] <= at and r[SWITCH_COLUMN] == old]
    after = [r for r in evals if r["frames"] >= at and r[SWITCH_COLUMN] == new]
    if not before or not after:
        return None
    pre, post = before[-1][RETURN], after[0][RETURN]
    back = next((r for r in after if r[RETURN] >= threshold(pre)), None)
    episodes = b.get("episodes")
    recovery = None if back is None else int(back["frames"]) - at
    return Switch(at, pre, post, recovery, None if episodes is None else int(episodes))


def mark_since_switch(runs: list[Run]) -> bool:
    """Give every row a run has in its final configuration ``SINCE``: its frames less the
    frame of the run's switch; a run that logs ``working_legs`` and never switched counts
    from its start. Rows before a switch (the evaluation right before it included) get
    none. Whether any run switched (else the axis says nothing and is left out)."""
    switched = False
    for run in runs:
        if not any(r.get(SWITCH_COLUMN) is not None for r in run.rows):
            continue
        change = change_rows(run)
        first, offset = (
            (0, 0) if change is None else (change[1], int(run.rows[change[1]]["frames"]))
        )
        switched |= change is not None
        for row in run.rows[first:]:
            if row.get("frames") is not None and row["frames"] >= offset:
                row[SINCE] = row["frames"] - offset
    return switched
