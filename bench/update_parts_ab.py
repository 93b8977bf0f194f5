"""The update with and without its two bit-identical savings, measured in one process.

ReLU in place (``stack._layers``) and Adam's fused kernel called directly
(``base.adam_step``) give the same numbers as the out-of-place ReLU and ``Optimizer.step``
they replaced. This script keeps those two here and swaps them in and out of one agent in
one process, chunk by chunk (the order flipped each round), so both sides see the same
host: this host's speed moves by tens of percent between windows and between processes.
The table quotes the median chunk rate of each side and the median of the rounds' ratios.

(``update_parts_ab_layout_epyc.md`` is this script's earlier form, at f0b0b64, which also
undid a features-first activation layout of the stacked forward: up to 7% faster in the
update, but a seed group's seed then drifted from its lone run beyond rounding
(``tests/test_seed_group.py``), so the layout was taken back out.)

    python bench/update_parts_ab.py --rounds 16 --note 'the study runs paused'
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import torch
from _common import host, write_results  # bench/, the script's own folder
from update_rate import agent_and_batch, update

import sacrl.algos.base as base
import sacrl.algos.stack as stack
import sacrl.algos.td3 as td3


def old_layers(linear, layers, x, fp32_out):
    """``stack._layers`` with the ReLU out of place, as before bd3f38b (fp32 updates)."""
    *hidden, (w_out, b_out) = layers
    for w, b in hidden:
        x = torch.relu(linear(x, w, b))
    return linear(x, w_out, b_out)


def old_adam_step(opt) -> None:
    opt.step()


NEW = {"layers": stack._layers, "adam": base.adam_step}
SIDES = {  # the update with these undone
    "both": {"layers": old_layers, "adam": old_adam_step},
    "ReLU in place": {**NEW, "layers": old_layers},
    "Adam call": {**NEW, "adam": old_adam_step},
}


def use(parts: dict) -> None:
    stack._layers = parts["layers"]
    base.adam_step = td3.adam_step = parts["adam"]


def cell(algo: str, env_name: str, before: dict, args) -> dict:
    agent, data = agent_and_batch(algo, env_name, args.batch)
    rates = {"before": [], "after": []}
    for i in range(args.rounds):
        for side in ("before", "after") if i % 2 == 0 else ("after", "before"):
            use(before if side == "before" else NEW)
            for _ in range(5):
                update(agent, data)
            start = time.perf_counter()
            for _ in range(args.chunk):
                update(agent, data)
            rates[side].append(args.chunk / (time.perf_counter() - start))
    use(NEW)
    pairs = [a / b for b, a in zip(rates["before"], rates["after"], strict=True)]
    return {"rates": rates, "ratio": statistics.median(pairs),
            "before": statistics.median(rates["before"]),
            "after": statistics.median(rates["after"])}  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--algos", nargs="+", default=["sac", "td3"])
    p.add_argument("--rounds", type=int, default=16)
    p.add_argument("--chunk", type=int, default=40, help="timed updates a side a round")
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--note", default="")
    p.add_argument("--name", default="update_parts_ab")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for env_name in args.envs:
        for algo in args.algos:
            for label, before in SIDES.items():
                r = cell(algo, env_name, before, args)
                rows.append({"env": env_name, "algo": algo, "against": label, **r})
                print(f"{env_name} {algo} vs {label}: {r['before']:.1f} -> {r['after']:.1f} "
                      f"updates/s, median ratio {r['ratio']:.3f}", flush=True)  # fmt: skip
    meta = {"command": "python bench/update_parts_ab.py " + " ".join(sys.argv[1:]),
            "host": host(), "date": time.strftime("%Y-%m-%d %H:%M"), "note": args.note,
            "threads": args.threads, "rounds": args.rounds, "chunk": args.chunk}  # fmt: skip
    lines = [
        f"Host: {meta['host']['cpu']}, {meta['host']['cores']} cores; torch threads "
        f"{args.threads}; {meta['date']}; batch {args.batch}, each algo's default networks, "
        f"K = 1; {args.rounds} rounds of {args.chunk} timed updates a side. {args.note}",
        "",
        "`undone`: what the `before` side undoes (both savings, or one of them).",
        "",
        "| env | algo | undone | before (updates/s) | now (updates/s) | median ratio |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['env']} | {r['algo']} | {r['against']} | {r['before']:.1f} | "
                     f"{r['after']:.1f} | {r['ratio']:.3f} |")  # fmt: skip
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
