"""The torch thread default against ``threads=1``, on an idle machine and beside a busy one.

SAC's fused update on Ant's shapes (batch 256, 256-256), timed in fresh processes (the
``--one`` mode of ``update_rate.py``) under three settings:

- ``old default``: a thread per core, OpenMP's own wait policy (threads spin while they
  wait: on a loaded machine they burn the core the work needs);
- ``new default``: a thread per core with ``OMP_WAIT_POLICY=PASSIVE``, which ``import
  sacrl`` sets unless the variable is already set;
- ``threads=1``.

and two conditions: idle, and beside one busy process (a pure-Python loop on one core).
The targets: new default idle at least as fast as the old default; beside the busy process
no slower than 1.5x ``threads=1``.

    python bench/threads.py --repeats 3 --updates 300
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent
RESULTS = HERE / "results"
SETTINGS = {
    "old default": (2, "unset"),
    "new default": (2, "PASSIVE"),
    "threads=1": (1, "unset"),
}


def rate(threads: int, policy: str, updates: int) -> float:
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if policy != "unset":
        env["OMP_WAIT_POLICY"] = policy
    cmd = [sys.executable, str(HERE / "update_rate.py"), "--one", "--algos", "sac",
           "--envs", "ant", "--threads", str(threads), "--updates", str(updates)]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if out.returncode:
        raise SystemExit(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])["updates_per_s"]


def measure(condition: str, args) -> dict[str, float]:
    """Median updates/s per setting, the settings interleaved within each repeat."""
    busy = None
    if condition == "beside a busy process":
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(1.0)
    try:
        seen = {name: [] for name in SETTINGS}
        for _ in range(args.repeats):
            for name, (threads, policy) in SETTINGS.items():
                seen[name].append(rate(threads, policy, args.updates))
    finally:
        if busy is not None:
            busy.kill()
    return {name: statistics.median(values) for name, values in seen.items()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--updates", type=int, default=300)
    p.add_argument("--name", default="threads")
    args = p.parse_args()
    table = {}
    for condition in ("idle", "beside a busy process"):
        table[condition] = measure(condition, args)
        print(condition, {k: round(v, 1) for k, v in table[condition].items()}, flush=True)
    write(table, args)


def write(table: dict, args) -> None:
    command = "python bench/threads.py " + " ".join(sys.argv[1:])
    RESULTS.mkdir(exist_ok=True)
    meta = {"command": command, "date": time.strftime("%Y-%m-%d %H:%M"), "cores": os.cpu_count()}
    (RESULTS / f"{args.name}.json").write_text(json.dumps({"meta": meta, "rows": table}, indent=1))
    lines = [f"# {args.name}", "", f"`{command}` ({meta['date']}, {meta['cores']} cores)", "",
             "SAC fused update, Ant shapes, batch 256, updates/s (median of "
             f"{args.repeats} fresh processes, {args.updates} timed updates each).", "",
             "| condition | old default | new default | threads=1 | new / old | "
             "new / threads=1 |", "|---|---|---|---|---|---|"]  # fmt: skip
    for condition, r in table.items():
        old, new, one = r["old default"], r["new default"], r["threads=1"]
        lines.append(f"| {condition} | {old:.1f} | {new:.1f} | {one:.1f} | {new / old:.2f} | "
                     f"{new / one:.2f} |")  # fmt: skip
    (RESULTS / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
