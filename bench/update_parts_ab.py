"""The update before and after bd3f38b's three changes, measured in one process.

bd3f38b changed the update in three ways: the stacked forward's activations features first
(``stack.forward``; numbers differ in the last bits), ReLU in place and Adam's fused kernel
called directly (``base.adam_step``; both the same numbers). This script keeps the previous
forward, ReLU and ``Optimizer.step`` call here and swaps them in and out of one agent in one
process, chunk by chunk (the order flipped each round), so both sides see the same host:
this host's speed moves by tens of percent between windows and between processes. The
table quotes the median chunk rate of each side and the median of the rounds' ratios.

    python bench/update_parts_ab.py --rounds 16 --note 'the study runs paused'
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import torch
import torch.nn.functional as F
from _common import host, write_results  # bench/, the script's own folder
from update_rate import random_batch, update

import sacrl.algos.base as base
import sacrl.algos.stack as stack
import sacrl.algos.td3 as td3


def old_layers(linear, layers, x, fp32_out):
    """``stack._layers`` before bd3f38b (out-of-place ReLU), for fp32 updates."""
    *hidden, (w_out, b_out) = layers
    for w, b in hidden:
        x = torch.relu(linear(x, w, b))
    return linear(x, w_out, b_out)


def old_forward(layers, x, fp32_out=True):
    """``stack.forward`` before bd3f38b: batched activations [n, B, features]."""
    if len(x) == 1:
        layers = [(w.squeeze(0), b.view(b.shape[-1])) for w, b in layers]
        return stack._layers(F.linear, layers, x[0], fp32_out).unsqueeze(0)
    return stack._layers(lambda h, w, b: torch.baddbmm(b, h, w.transpose(1, 2)), layers, x,
                         fp32_out)  # fmt: skip


NEW = {"forward": stack.forward, "layers": stack._layers, "adam": base.adam_step}
SIDES = {
    "before": {"forward": old_forward, "layers": old_layers, "adam": lambda opt: opt.step()},
    "layout only": {**NEW, "forward": old_forward},  # before: the old layout alone
}


def use(parts: dict) -> None:
    stack.forward, stack._layers = parts["forward"], parts["layers"]
    base.adam_step = td3.adam_step = parts["adam"]


def cell(algo: str, env_name: str, before: dict, args) -> dict:
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from sacrl.app import config_dir
    from sacrl.envs import make_env

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={algo}", f"env={env_name}"])
    env = make_env(cfg.env, seed=0)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    data = random_batch(env, args.batch)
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
        "`before`: all three changes undone; `layout only`: only the forward's layout undone.",
        "",
        "| env | algo | against | before (updates/s) | bd3f38b (updates/s) | median ratio |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['env']} | {r['algo']} | {r['against']} | {r['before']:.1f} | "
                     f"{r['after']:.1f} | {r['ratio']:.3f} |")  # fmt: skip
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
