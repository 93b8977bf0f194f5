"""TD3's update with the batched weight gradients taken straight into the gradient's layout
(``stack._batched_weight_grad``'s direct product) against the product then a transposed
copy, alternated chunk by chunk in one process: what a fresh-process A/B cannot resolve on
a host whose speed drifts more between processes than the change is worth.

Each chunk runs ``--updates`` updates under the profiler; per update: the ATen ops' self
time (all ops; ``copy_``; ``bmm``) and, from unprofiled chunks beside them, the wall time.
Medians over ``--rounds`` rounds, the two ways' order swapped each round.

    python bench/weight_grad_ab.py --rounds 8 --name weight_grad_ab_xeon
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from _common import host, write_results  # bench/, the script's own folder
from update_rate import agent_and_batch, update

WAYS = {"direct": True, "copy": False}


def chunk(agent, batch, updates: int, profiled: bool) -> dict:
    from torch.profiler import ProfilerActivity, profile

    if not profiled:
        start = time.perf_counter()
        for _ in range(updates):
            update(agent, batch)
        return {"wall": (time.perf_counter() - start) / updates * 1e6}
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(updates):
            update(agent, batch)
    ops = {e.key: e.self_cpu_time_total / updates for e in prof.key_averages()}
    return {"ops": sum(ops.values()), "copy_": ops.get("aten::copy_", 0.0),
            "bmm": ops.get("aten::bmm", 0.0)}  # fmt: skip


def measure(env: str, args) -> dict:
    import torch

    from sacrl.algos import stack

    torch.set_num_threads(args.threads)
    agent, batch = agent_and_batch("td3", env, args.batch)
    for _ in range(30):  # warm; the first call of each shape checks the direct product
        update(agent, batch)
    checked = dict(stack._DIRECT_WEIGHT_GRAD)
    if not all(checked.values()):
        sys.exit(f"{env}: the direct product does not give autograd's bits here: {checked}")
    samples = {way: [] for way in WAYS}
    for r in range(args.rounds):
        for way in list(WAYS) if r % 2 == 0 else list(WAYS)[::-1]:
            stack._DIRECT_WEIGHT_GRAD.update(dict.fromkeys(checked, WAYS[way]))
            s = chunk(agent, batch, args.updates, profiled=True)
            s.update(chunk(agent, batch, args.updates, profiled=False))
            samples[way].append(s)
    stack._DIRECT_WEIGHT_GRAD.update(checked)
    row = {"env": env, "layers_checked": len(checked)}
    for way, runs in samples.items():
        for key in runs[0]:
            row[f"{way}_{key}_us"] = statistics.median(s[key] for s in runs)
    row["wall_ratio_pairs"] = statistics.median(
        c["wall"] / d["wall"] for d, c in zip(samples["direct"], samples["copy"], strict=True)
    )
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--rounds", type=int, default=8)
    p.add_argument("--updates", type=int, default=50)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--name", default="weight_grad_ab")
    args = p.parse_args()
    meta = {"command": "python bench/" + " ".join(sys.argv), **host(), **vars(args)}
    rows = [measure(env, args) for env in args.envs]
    body = [
        f"Host: {meta['cpu']}, {meta['cores']} cores; torch threads {args.threads}; TD3, "
        f"batch {args.batch}, 400-300; {args.rounds} rounds of {args.updates} updates a way "
        "(profiled, then unprofiled); medians, microseconds per update.",
        "",
        "| env | ops, direct | ops, copy | copy_ direct | copy_ copy | bmm direct | bmm copy "
        "| wall direct | wall copy | copy / direct wall (pairs) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [f"{r[f'{w}_{k}_us']:.0f}" for k in ("ops", "copy_", "bmm", "wall") for w in WAYS]
        body.append(f"| {r['env']} | " + " | ".join(cells) + f" | {r['wall_ratio_pairs']:.3f} |")
    write_results(args.name, meta, rows, body)


if __name__ == "__main__":
    main()
