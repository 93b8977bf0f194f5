"""``metrics.csv``: the run's plain record, one row per log point, read by reports and resume.

The header grows when a new column appears (rare: the file is rewritten once, atomically).
Rows are flushed as they are written, so a killed run keeps every row it logged.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

FIRST_COLUMNS = ["frames", "episodes", "updates", "wall_s"]


def _fmt(value) -> str:
    """Empty = not logged on this row; a non-finite number is written as such (nan, inf)."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_metrics(path: str | Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class MetricsFile:
    """Append-only CSV with a header; ``truncate_after(frames)`` is used on resume."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.columns: list[str] = list(FIRST_COLUMNS)
        self._file = None
        self.rows = 0  # rows in the file once ``truncate_after`` has run, then each one logged
        if self.path.exists():
            self._drop_partial_line()
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), None)
            if header:
                self.columns = header

    def _drop_partial_line(self) -> None:
        """A process killed mid-write leaves a last line without its newline: not a row."""
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            tmp = self.path.with_suffix(".csv.tmp")
            tmp.write_bytes(data[: data.rfind(b"\n") + 1])
            os.replace(tmp, self.path)

    def truncate_after(self, frames: int) -> None:
        """Drop rows logged after ``frames`` (a run that died after its last checkpoint)."""
        if not self.path.exists():
            return
        rows = [r for r in read_metrics(self.path) if int(r["frames"]) <= frames]
        self._rewrite(rows)

    def _rewrite(self, rows: list[dict]) -> None:
        self.close()
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.columns, restval="")
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, self.path)
        self.rows = len(rows)

    def log(self, row: dict[str, float]) -> None:
        new = [k for k in row if k not in self.columns]
        if new:
            self.columns += new
            old = read_metrics(self.path) if self.path.exists() else []
            self._rewrite(old)
        if self._file is None:
            fresh = not self.path.exists()
            self._file = open(self.path, "a", newline="")
            if fresh:
                csv.writer(self._file).writerow(self.columns)
        csv.writer(self._file).writerow([_fmt(row.get(c)) for c in self.columns])
        self._file.flush()
        self.rows += 1

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
