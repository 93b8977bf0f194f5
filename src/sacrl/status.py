"""``status.json`` in a run folder: running, done, interrupted or failed (with the error).

Written when a run starts and when it ends, so a grid's report can list runs that failed
or never finished (a killed process leaves ``running`` behind) instead of dropping them.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from pathlib import Path

FILE = "status.json"
# Exit codes of ``python -m sacrl`` (README: "Exit codes"), by how the run ended.
EXIT = {"done": 0, "failed": 1, "config": 2, "interrupted": 3, "diverged": 4}


def write(run_dir: str | Path, status: str, **fields) -> None:
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    record = {"status": status, "time": time.strftime("%Y-%m-%dT%H:%M:%S"), **fields}
    tmp = run_dir / (FILE + ".tmp")
    tmp.write_text(json.dumps(record, indent=1))
    os.replace(tmp, run_dir / FILE)


def write_failure(run_dir: str | Path, err: BaseException) -> None:
    """Best effort: with the disk full this write fails too, and the error that stopped the
    run is the one to report."""
    kind = "interrupted" if isinstance(err, KeyboardInterrupt) else "failed"
    tb = "".join(traceback.format_exception(type(err), err, err.__traceback__))
    error = f"{type(err).__name__}: {err}"
    try:
        write(run_dir, kind, error=error, traceback=tb[-8000:])
    except OSError:
        Path(run_dir, FILE + ".tmp").unlink(missing_ok=True)
        _overwrite(Path(run_dir) / FILE, {"status": kind, "error": error[:300]})


def _overwrite(path: Path, record: dict) -> None:
    """On a full disk a new file gets no space, but status.json's own first block is there:
    the short record is written over it in place (best effort: nothing else can be done)."""
    try:
        with open(path, "r+") as f:
            f.write(json.dumps(record))
            f.truncate()
    except OSError:
        pass


def read(run_dir: str | Path) -> dict | None:
    path = Path(run_dir) / FILE
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
