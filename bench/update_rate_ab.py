"""Update rates of two checkouts of sacrl measured alternately in one window: for each
repeat, every (env, algo) row runs the old checkout then the new one, each measurement a
fresh process of that checkout's own ``bench/update_rate.py --one`` (its sacrl on the path).
The table quotes medians and new / old per row.

``--clock cpu`` times the updates by the process's CPU time instead, at one torch thread
(every kernel on the main thread), the fastest of five chunks: a measure that other work on
the machine disturbs far less than wall time (cache and clock effects remain), for when the
machine cannot be quiet.

    python bench/update_rate_ab.py --old /tmp/wt_base --new . --repeats 5 \\
        --name update_rate_one_impl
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

from _common import write_results  # bench/, the script's own folder
from update_rate import rate_arguments


def commit(tree: Path) -> str:
    out = subprocess.run(["git", "-C", str(tree), "log", "-1", "--format=%h %s"],
                         capture_output=True, text=True, check=True)  # fmt: skip
    return out.stdout.strip()[:100]


# One measurement by CPU time, in the checkout's own sacrl and bench/update_rate.py (whose
# update call is the checkout's: update(agent, batch) now, agent.update(batch) before).
CPU_ONE = """
import json, sys, time, torch
import update_rate as ur
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from sacrl.app import config_dir
from sacrl.envs import make_env
algo, env_name, batch, n = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
torch.set_num_threads(1)
torch.manual_seed(0)
with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
    cfg = compose("config", overrides=[f"algo={algo}", f"env={env_name}"])
env = make_env(cfg.env, seed=0)
agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
data = ur.random_batch(env, batch)
step = (lambda: ur.update(agent, data)) if hasattr(ur, "update") else (lambda: agent.update(data))
for _ in range(21):
    step()
chunks = []
for _ in range(5):  # the fastest fifth: the least disturbed by the machine's other work
    start = time.process_time()
    for _ in range(n // 5):
        step()
    chunks.append(time.process_time() - start)
print(json.dumps({"updates_per_s": (n // 5) / min(chunks)}))
"""


def measure(tree: Path, algo: str, env: str, args) -> float:
    if args.clock == "cpu":
        cmd = [sys.executable, "-c", CPU_ONE, algo, env, str(args.batch), str(args.updates)]
        return _run(tree, cmd, {"PYTHONPATH": f"{tree / 'src'}:{tree / 'bench'}"}, "1")
    cmd = [sys.executable, str(tree / "bench" / "update_rate.py"), "--one"]
    cmd += ["--algos", algo, "--envs", env, "--threads", str(args.threads)]
    cmd += ["--batch", str(args.batch), "--updates", str(args.updates)]
    return _run(tree, cmd, {"PYTHONPATH": str(tree / "src")}, str(args.threads))


def _run(tree: Path, cmd: list[str], extra: dict, threads: str) -> float:
    environ = {**os.environ, **extra, "OMP_NUM_THREADS": threads}
    out = subprocess.run(cmd, capture_output=True, text=True, env=environ, cwd=tree)
    if out.returncode:
        raise SystemExit(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])["updates_per_s"]


def order(repeat: int) -> tuple[str, str]:
    """Which checkout runs first in a pair: old on even repeats, new on odd ones, so that
    an order effect (the second of two back-to-back processes measured slower or faster)
    falls on both sides equally."""
    return ("old", "new") if repeat % 2 == 0 else ("new", "old")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--old", type=Path, required=True)
    p.add_argument("--new", type=Path, default=Path("."))
    rate_arguments(p, repeats=5)
    p.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    p.add_argument("--name", default="update_rate_ab")
    args = p.parse_args()
    trees = {"old": args.old.resolve(), "new": args.new.resolve()}
    rows = [(env, algo) for env in args.envs for algo in args.algos]
    rates = {(env, algo, side): [] for env, algo in rows for side in trees}
    start = time.time()
    for repeat in range(args.repeats):
        for env, algo in rows:
            for side in order(repeat):
                rates[env, algo, side].append(measure(trees[side], algo, env, args))
            old, new = rates[env, algo, "old"][-1], rates[env, algo, "new"][-1]
            first = order(repeat)[0]
            print(f"{repeat} {env} {algo}: old {old:.1f} new {new:.1f} ({first} first)", flush=True)
    window = time.time() - start
    write(args, trees, rows, rates, window)


def write(args, trees, rows, rates, window: float) -> None:
    command = "python bench/update_rate_ab.py " + " ".join(sys.argv[1:])
    table = []
    for env, algo in rows:
        old = statistics.median(rates[env, algo, "old"])
        new = statistics.median(rates[env, algo, "new"])
        pairs = zip(rates[env, algo, "old"], rates[env, algo, "new"], strict=True)
        paired = [n / o for o, n in pairs]
        table.append({"env": env, "algo": algo, "old": rates[env, algo, "old"],
                      "new": rates[env, algo, "new"], "median_old": old,
                      "median_new": new, "ratio": new / old,
                      "paired_ratios": paired,
                      "median_paired_ratio": statistics.median(paired)})  # fmt: skip
    commits = {side: commit(tree) for side, tree in trees.items()}
    clock = (f"wall time, torch threads {args.threads}" if args.clock == "wall"
             else "process CPU time (fastest fifth), torch threads 1")  # fmt: skip
    meta = {"command": command, "commits": commits, "window_s": round(window), "clock": args.clock,
            "threads": args.threads, "batch": args.batch, "updates": args.updates,
            "repeats": args.repeats, "date": time.strftime("%Y-%m-%d %H:%M")}  # fmt: skip
    lines = [
        f"- old: `{commits['old']}`",
        f"- new: `{commits['new']}`",
        "",
        f"Updates per second at K = 1 (one seed), batch {args.batch}, each algo's default "
        f"networks, {clock}, {args.updates} timed updates after 21 "
        f"untimed, a fresh process per measurement; old and new alternate row by row in one "
        f"window of {window / 60:.1f} min, {args.repeats} repeats (old first in even "
        f"repeats, new first in odd ones); medians, and the median of each repeat's "
        f"new / old pair.",
        "",
        "| env | algo | old updates/s | new updates/s | new / old | median pair ratio |",
        "|---|---|---|---|---|---|",
    ]
    for r in table:
        lines.append(f"| {r['env']} | {r['algo']} | {r['median_old']:.1f} | "
                     f"{r['median_new']:.1f} | {r['ratio']:.3f} | "
                     f"{r['median_paired_ratio']:.3f} |")  # fmt: skip
    write_results(args.name, meta, table, lines)


if __name__ == "__main__":
    main()
