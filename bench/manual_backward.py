"""What autograd costs in a critic step: TD3's twin critics, forward and backward, by
autograd against a hand-written backward with the same kernels.

The critics are sacrl's own (``StackedMLP``, twin 400-300 ReLU, Ant's 27 + 8 inputs, batch
256); the loss is TD3's squared error summed over the twins against a fixed target. The
autograd way is the algorithm's (``q(x)``, ``loss.backward()`` into the zeroed flat gradient
buffer); the hand-written way runs the forward under ``no_grad`` and writes each layer's
weight and bias gradients straight into that buffer (``bmm(..., out=)``, ``sum(..., out=)``),
the ReLU backward as a mask. It checks that both give the same gradients bit for bit, then
times them alternately in one process; the ratio is the median of the rounds' ratios.

    python bench/manual_backward.py --note 'the study runs paused'
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import torch
from _common import host, write_results  # bench/, the script's own folder

from sacrl.algos.stack import StackedMLP


def critic(batch: int, obs: int, act: int):
    torch.manual_seed(0)
    q = StackedMLP(1, [obs + act, 400, 300, 1], "cpu", twins=2, lone="stack")
    x = torch.randn(1, batch, obs + act)
    y = torch.randn(1, batch)
    return q, x, y


def by_autograd(q: StackedMLP, x, y) -> torch.Tensor:
    q.flat.data.grad.zero_()
    loss = (q(x).squeeze(-1) - y[:, None]).pow(2).mean(-1).sum()
    loss.backward()
    return loss.detach()


def by_hand(q: StackedMLP, x, y) -> torch.Tensor:
    """The same loss and gradients without autograd: each layer's gradients written in place
    into the flat buffer's views (the twins: the input expanded as ``StackedMLP`` does)."""
    grads = dict(zip(q.flat.names, q.flat.views(q.flat.data.grad), strict=True))
    (w0, b0), (w1, b1), (w2, b2) = [(w.detach(), b.detach()) for w, b in q.layers]
    g_w = [grads[f"weights.{i}"] for i in range(3)]
    g_b = [grads[f"biases.{i}"] for i in range(3)]
    with torch.no_grad():
        h0 = x.expand(2, *x.shape[1:])
        h1 = torch.relu_(torch.baddbmm(b0, h0, w0.transpose(1, 2)))
        h2 = torch.relu_(torch.baddbmm(b1, h1, w1.transpose(1, 2)))
        err = torch.baddbmm(b2, h2, w2.transpose(1, 2)).squeeze(-1) - y
        loss = err.pow(2).mean(-1).sum()
        g = (err * (2.0 / err.shape[-1])).unsqueeze(-1)
        for k, (h, w) in enumerate(((h2, w2), (h1, w1), (h0, None))):
            layer = 2 - k
            torch.bmm(g.transpose(1, 2), h, out=g_w[layer])
            torch.sum(g, 1, keepdim=True, out=g_b[layer])
            if w is not None:
                g = torch.bmm(g, w).mul_(h > 0)
    return loss


def timed(fn, q, x, y, reps: int) -> float:
    for _ in range(5):
        fn(q, x, y)
    t0 = time.perf_counter()
    for _ in range(reps):
        fn(q, x, y)
    return (time.perf_counter() - t0) / reps * 1e3


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rounds", type=int, default=9)
    p.add_argument("--reps", type=int, default=100)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--note", default="")
    p.add_argument("--name", default="manual_backward")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    q, x, y = critic(256, 27, 8)
    loss_a = by_autograd(q, x, y)
    grad_a = q.flat.data.grad.clone()
    loss_h = by_hand(q, x, y)
    same = torch.equal(grad_a, q.flat.data.grad) and torch.equal(loss_a, loss_h)
    auto, hand = [], []
    for _ in range(args.rounds):
        auto.append(timed(by_autograd, q, x, y, args.reps))
        hand.append(timed(by_hand, q, x, y, args.reps))
    ratio = statistics.median(h / a for a, h in zip(auto, hand, strict=True))
    meta = {"command": "python " + " ".join(sys.argv), **host(), "threads": args.threads,
            "note": args.note, "bit_identical": same}  # fmt: skip
    rows = [{"autograd_ms": a, "by_hand_ms": h} for a, h in zip(auto, hand, strict=True)]
    body = [
        f"Host: {meta['cpu']}, {meta['cores']} cores; torch threads {args.threads}; "
        f"{time.strftime('%Y-%m-%d %H:%M')}; TD3's twin critics (400-300, Ant's 35 inputs, "
        f"batch 256), forward and backward; {args.rounds} rounds of {args.reps}. {args.note}",
        "",
        f"Same loss and gradients bit for bit: {same}.",
        "",
        "| way | ms (median of rounds) |",
        "|---|---|",
        f"| autograd | {statistics.median(auto):.3f} |",
        f"| by hand | {statistics.median(hand):.3f} |",
        f"| by hand / autograd (median of the rounds' ratios) | {ratio:.3f} |",
    ]
    write_results(args.name, meta, rows, body)


if __name__ == "__main__":
    main()
