"""The torch thread default against ``runtime.threads=1``, on an idle machine and beside a busy one.

SAC's fused update on Ant's shapes (batch 256, 256-256), timed in fresh processes (the
``--one`` mode of ``update_rate.py``) under these settings:

- ``old default``: a thread per core, OpenMP's own wait policy (threads that wait spin: on a
  loaded machine they burn the core the work needs);
- ``passive wait``: the same with ``OMP_WAIT_POLICY=PASSIVE`` (waiting threads sleep);
- ``spin 10k``: the same with ``GOMP_SPINCOUNT=10000`` (a short spin, then sleep);
- ``new default``: ``runtime.threads: null`` as sacrl now takes it, a thread per core that is idle
  when the run starts (``rundir.default_threads``, measured from /proc/stat);
- ``runtime.threads=1``.

and two conditions: idle, and beside one busy process (a pure-Python loop on one core).
The targets: the new default idle at least as fast as the old default; beside the busy
process no slower than 1.5x ``runtime.threads=1``.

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
SETTINGS = {  # name: (torch threads, or None for the default's choice; environment)
    "old default": (2, {}),
    "passive wait": (2, {"OMP_WAIT_POLICY": "PASSIVE"}),
    "spin 10k": (2, {"GOMP_SPINCOUNT": "10000"}),
    "new default": (None, {}),
    "runtime.threads=1": (1, {}),
}


def rate(threads: int | None, extra: dict, updates: int) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    env.update(extra)
    if threads is None:  # what sacrl picks for threads: null, measured now
        from sacrl.rundir import default_threads

        threads = default_threads()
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
            for name, (threads, extra) in SETTINGS.items():
                seen[name].append(rate(threads, extra, args.updates))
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
    names = list(SETTINGS)
    lines = [f"# {args.name}", "", f"`{command}` ({meta['date']}, {meta['cores']} cores)", "",
             "SAC fused update, Ant shapes, batch 256, updates/s (median of "
             f"{args.repeats} fresh processes, {args.updates} timed updates each). "
             "new / old and new / runtime.threads=1 are the default's ratios.", "",
             "| condition | " + " | ".join(names) + " | new / old | new / runtime.threads=1 |",
             "|---" * (len(names) + 3) + "|"]  # fmt: skip
    for condition, r in table.items():
        cells = " | ".join(f"{r[n]:.1f}" for n in names)
        new = r["new default"]
        lines.append(f"| {condition} | {cells} | {new / r['old default']:.2f} | "
                     f"{new / r['runtime.threads=1']:.2f} |")  # fmt: skip
    (RESULTS / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
