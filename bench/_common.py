"""What the bench scripts share: a result written as bench/results/<name>.json and .md."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def write_results(name: str, meta: dict, rows: list, body: list[str]) -> None:
    """``<name>.json`` (``meta`` and ``rows``) and ``<name>.md``: a title, the command
    (``meta["command"]``), then ``body``; the markdown is printed too."""
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    lines = [f"# {name}", "", f"`{meta['command']}`", "", *body]
    (RESULTS / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def host() -> dict:
    """The CPU's model name, its cores and the load average when the measurement began."""
    cpu = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if "model name" in line),
        platform.processor(),
    )
    return {"cpu": cpu, "cores": os.cpu_count(), "loadavg_start": open("/proc/loadavg").read()}
