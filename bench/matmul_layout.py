"""The three batched matmuls of a stacked layer in the two activation layouts, in isolation.

Batch-first (activations [n, B, in], the stacked forward's): forward baddbmm(b, x, w^T),
input gradient g w, weight gradient x^T g (the transpose of the weight's layout).
Features-first ([n, in, B], tried in bd3f38b and taken out again: a seed group's seed
drifted from its lone run): forward baddbmm(b, w, h), input gradient w^T g, weight gradient
g h^T (the weight's own layout). Microseconds a call: each round times every op both ways
(the order flipped every round); the table quotes the medians over rounds of each way and
of the rounds' ratios.

    python bench/matmul_layout.py --note 'the study runs paused'
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from _common import host, write_results  # bench/, the script's own folder

# (n, B, in, out): the mid layers of TD3 (400-300) and SAC (256-256) twin critics, and
# TD3's first critic layer on Ant (105 + 8 inputs)
SHAPES = [(2, 256, 400, 300), (2, 256, 256, 256), (2, 256, 113, 400)]


def call_us(f, calls: int) -> float:
    for _ in range(5):
        f()
    start = time.perf_counter()
    for _ in range(calls):
        f()
    return (time.perf_counter() - start) / calls * 1e6


def ways(n: int, batch: int, fan_in: int, fan_out: int) -> dict:
    import torch

    x, g = torch.randn(n, batch, fan_in), torch.randn(n, batch, fan_out)
    w, b = torch.randn(n, fan_out, fan_in), torch.randn(n, 1, fan_out)
    h, gf, bf = x.transpose(1, 2).contiguous(), g.transpose(1, 2).contiguous(), b.transpose(1, 2)
    return {
        "batch_first": {
            "forward": lambda: torch.baddbmm(b, x, w.transpose(1, 2)),
            "input_grad": lambda: torch.bmm(g, w),
            "weight_grad": lambda: torch.bmm(x.transpose(1, 2), g),
        },
        "features_first": {
            "forward": lambda: torch.baddbmm(bf, w, h),
            "input_grad": lambda: torch.bmm(w.transpose(1, 2), gf),
            "weight_grad": lambda: torch.bmm(gf, h.transpose(1, 2)),
        },
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--calls", type=int, default=100)
    p.add_argument("--rounds", type=int, default=9)
    p.add_argument("--note", default="")
    p.add_argument("--name", default="matmul_layout")
    args = p.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    rows = []
    for shape in SHAPES:
        by_way = ways(*shape)
        times = {(layout, op): [] for layout, ops in by_way.items() for op in ops}
        for i in range(args.rounds):
            for layout in sorted(by_way, reverse=bool(i % 2)):
                for op, f in by_way[layout].items():
                    times[layout, op].append(call_us(f, args.calls))
        rows.append({"shape": list(shape), "us": {f"{k[0]}/{k[1]}": v for k, v in times.items()}})
    meta = {"command": "python bench/" + " ".join([__file__.split("/")[-1], *sys.argv[1:]]),
            "threads": args.threads, "note": args.note, "host": host(),
            "date": time.strftime("%Y-%m-%d %H:%M")}  # fmt: skip
    lines = [
        f"Host: {meta['host']['cpu']}, {meta['host']['cores']} cores; torch threads "
        f"{args.threads}; {meta['date']}. {args.note}",
        "",
        "| shape (n, B, in, out) | op | batch-first (us) | features-first (us) "
        "| ratio (median of rounds) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        for op in ("forward", "input_grad", "weight_grad"):
            old, new = r["us"][f"batch_first/{op}"], r["us"][f"features_first/{op}"]
            ratio = statistics.median(b / a for a, b in zip(old, new, strict=True))
            lines.append(
                f"| {tuple(r['shape'])} | {op} | {statistics.median(old):.0f} | "
                f"{statistics.median(new):.0f} | {ratio:.2f} |"
            )
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
