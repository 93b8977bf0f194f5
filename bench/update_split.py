"""Where an update's time goes: its matmuls, its other ops, and the Python between them.

Per env and algo, in one process: the update (``update_rate.update`` on a fixed random batch,
each algo's default networks) timed plainly, then under ``torch.profiler``, which gives the
self time of the ATen ops and of the matmul ops (``bmm``, ``baddbmm``, ``addmm``, ``mm``);
the matmul FLOPs come from ``torch.utils.flop_counter``. What is neither op is the Python
and the dispatch between them. Medians over ``--rounds`` (plain and profiled alternate).

    python bench/update_split.py --note 'the study runs paused'
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import torch
from _common import host, write_results  # bench/, the script's own folder
from torch.profiler import ProfilerActivity, profile
from torch.utils.flop_counter import FlopCounterMode
from update_rate import agent_and_batch, update

MATMULS = ("aten::bmm", "aten::baddbmm", "aten::addmm", "aten::mm")


def split(algo: str, env: str, args) -> dict:
    agent, data = agent_and_batch(algo, env, args.batch)
    for _ in range(20):
        update(agent, data)
    with FlopCounterMode(display=False) as flops:
        for _ in range(2):  # TD3: an actor step every other update
            update(agent, data)
    gflop = flops.get_total_flops() / 2 / 1e9
    parts = {"plain_ms": [], "profiled_ms": [], "ops_ms": [], "matmul_ms": []}
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        for _ in range(args.updates):
            update(agent, data)
        parts["plain_ms"].append((time.perf_counter() - t0) / args.updates * 1e3)
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            t0 = time.perf_counter()
            for _ in range(args.updates):
                update(agent, data)
            parts["profiled_ms"].append((time.perf_counter() - t0) / args.updates * 1e3)
        events = prof.key_averages()
        per = 1e3 * args.updates  # us in all -> ms an update
        parts["ops_ms"].append(sum(e.self_cpu_time_total for e in events) / per)
        parts["matmul_ms"].append(
            sum(e.self_cpu_time_total for e in events if e.key in MATMULS) / per
        )
    med = {k: statistics.median(v) for k, v in parts.items()}
    return {"env": env, "algo": algo, "gflop": gflop, "rounds": parts, **med,
            "matmul_gflops": gflop / med["matmul_ms"] * 1e3}  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--algos", nargs="+", default=["sac", "td3"])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--updates", type=int, default=200)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--note", default="")
    p.add_argument("--name", default="update_split")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    rows = [split(algo, env, args) for env in args.envs for algo in args.algos]
    meta = {"command": "python bench/update_split.py " + " ".join(sys.argv[1:]),
            "host": host(), "date": time.strftime("%Y-%m-%d %H:%M"), "note": args.note,
            "threads": args.threads, "rounds": args.rounds, "updates": args.updates}  # fmt: skip
    lines = [
        f"Host: {meta['host']['cpu']}, {meta['host']['cores']} cores; torch threads "
        f"{args.threads}; {meta['date']}; batch {args.batch}, each algo's default networks "
        f"(sac 256-256, td3 400-300), K = 1; medians of {args.rounds} rounds of "
        f"{args.updates} updates. {args.note}",
        "",
        "`plain`: an update's wall time unprofiled; `profiled`: under the profiler; `ops`: "
        "the ATen ops' self time; `matmuls`: that of bmm, baddbmm, addmm and mm; `between`: "
        "profiled minus ops (Python and dispatch).",
        "",
        "| env | algo | plain (ms) | profiled (ms) | matmuls (ms) | other ops (ms) | between "
        "(ms) | matmuls / plain | matmul GFLOP | matmul GFLOP/s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['algo']} | {r['plain_ms']:.2f} | {r['profiled_ms']:.2f} | "
            f"{r['matmul_ms']:.2f} | {r['ops_ms'] - r['matmul_ms']:.2f} | "
            f"{r['profiled_ms'] - r['ops_ms']:.2f} | {r['matmul_ms'] / r['plain_ms']:.2f} | "
            f"{r['gflop']:.3f} | {r['matmul_gflops']:.0f} |"
        )
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
