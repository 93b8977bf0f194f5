"""Terminal progress: frames done of total, frames/s, last eval return, time left.

Quiet when stderr is not a terminal (logs stay readable); ``progress=true|false`` forces it.
"""

from __future__ import annotations

import sys

from tqdm import tqdm


class Progress:
    def __init__(self, total: int, initial: int = 0, enabled: str | bool = "auto"):
        if enabled == "auto":
            enabled = sys.stderr.isatty()
        self.bar = (
            tqdm(total=total, initial=initial, unit="frame", unit_scale=True, dynamic_ncols=True)
            if enabled
            else None
        )
        self.last_eval: float | None = None

    def update(self, frames: int, eval_return: float | None = None) -> None:
        if self.bar is None:
            return
        if eval_return is not None:
            self.last_eval = eval_return
            self.bar.set_postfix(eval_return=f"{eval_return:.2f}", refresh=False)
        self.bar.update(frames)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
