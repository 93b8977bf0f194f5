"""The compute ceiling of an off-policy update on this machine: matmul FLOPs per update
(counted by ``torch.utils.flop_counter`` on a real update of each algo, Ant and Reacher
sizes) against the matmul rate the CPU reaches, fp32 and bf16, at the update's own shapes
and at a large square shape. ceiling = rate / FLOPs: the updates per second if the update
did nothing but its matmuls at that rate.

    python bench/matmul_ceiling.py
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).parent))
from update_rate import random_batch, update  # noqa: E402

RESULTS = Path(__file__).parent / "results"
# (batch of stacked members, rows, in, out): a twin-Q hidden layer of the update, the
# actor's, and a large square matmul for the machine's best case.
SHAPES = {
    "update layer [2x256x256]@[256x256]": (2, 256, 256, 256),
    "actor layer [256x256]@[256x256]": (1, 256, 256, 256),
    "square 2048": (1, 2048, 2048, 2048),
}


def matmul_rate(shape, dtype, seconds: float) -> float:
    """GFLOP/s of ``baddbmm`` at ``shape`` (best of three timed windows)."""
    b, m, k, n = shape
    x, w = torch.randn(b, m, k, dtype=dtype), torch.randn(b, n, k, dtype=dtype)
    bias = torch.randn(b, 1, n, dtype=dtype)
    flops = 2 * b * m * k * n
    for _ in range(3):
        torch.baddbmm(bias, x, w.transpose(1, 2))
    best = 0.0
    for _ in range(3):
        calls, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / 3:
            torch.baddbmm(bias, x, w.transpose(1, 2))
            calls += 1
        best = max(best, flops * calls / (time.perf_counter() - start) / 1e9)
    return best


def update_flops(algo: str, env_name: str) -> float:
    """Matmul FLOPs of one update (SAC, SAC-V; TD3 averaged over its policy delay)."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate
    from torch.utils.flop_counter import FlopCounterMode

    from sacrl.app import config_dir
    from sacrl.envs import make_env

    overrides = [f"algo={algo}", f"env={env_name}", "algo.hidden_sizes=[256,256]"]
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    env = make_env(cfg.env, seed=0)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    batch = random_batch(env, 256)
    steps = int(cfg.algo.get("policy_delay", 1))
    counter = FlopCounterMode(display=False)
    with counter:
        for _ in range(steps):
            update(agent, batch)
    return counter.get_total_flops() / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--note", default="")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    rates = {
        dtype: {name: matmul_rate(shape, getattr(torch, dtype), args.seconds)
                for name, shape in SHAPES.items()}
        for dtype in ("float32", "bfloat16")
    }  # fmt: skip
    flops = {
        f"{algo} {env}": update_flops(algo, env)
        for env in ("ant", "reacher")
        for algo in ("sac", "sac_v", "td3")
    }
    record = {
        "command": "python " + shlex.join(sys.argv),
        "threads": args.threads,
        "note": args.note,
        "gflops_per_s": rates,
        "update_gflop": {k: v / 1e9 for k, v in flops.items()},
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "matmul_ceiling.json").write_text(json.dumps(record, indent=2))
    layer = "update layer [2x256x256]@[256x256]"
    lines = [
        "# The matmul ceiling of an update",
        "",
        f"`{record['command']}` ({time.strftime('%Y-%m-%d %H:%M')}, torch threads "
        f"{args.threads}). {args.note}",
        "",
        "Matmul rate (`baddbmm`, best of three windows), GFLOP/s:",
        "",
        "| shape | fp32 | bf16 |",
        "|---|---|---|",
        *(
            f"| {name} | {rates['float32'][name]:.0f} | {rates['bfloat16'][name]:.0f} |"
            for name in SHAPES
        ),
        "",
        "Matmul FLOPs of one update (batch 256, 256-256; `torch.utils.flop_counter`; TD3 "
        "averaged over its policy delay) and the updates per second if an update did "
        f"nothing but its matmuls at the rate of the update's own layer shape ({layer}):",
        "",
        "| algo, env | GFLOP per update | ceiling fp32 (updates/s) | ceiling bf16 (updates/s) |",
        "|---|---|---|---|",
        *(
            f"| {key} | {flops[key] / 1e9:.3f} | {rates['float32'][layer] * 1e9 / flops[key]:.0f}"
            f" | {rates['bfloat16'][layer] * 1e9 / flops[key]:.0f} |"
            for key in flops
        ),
    ]
    (RESULTS / "matmul_ceiling.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
