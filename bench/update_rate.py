"""Gradient updates per second of each algorithm alone, on a fixed batch (no env, no buffer).

The algorithm is built from its Hydra config exactly as a run builds it, on the env's shapes;
the batch is random data of those shapes (batch 256 by default). Each measurement runs in a
fresh subprocess; the table quotes the median over repeats, and the first call's time apart
from the steady rate. Overrides after ``--`` go to the algorithm's config.

    python bench/update_rate.py --envs reacher ant --algos sac sac_v td3 --repeats 3
    python bench/update_rate.py --algos td3 --name update_rate_wide -- algo.hidden_sizes=[400,300]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

from _common import write_results  # bench/, the script's own folder


def random_batch(env, size: int):
    import torch
    from tensordict import TensorDict

    g = torch.Generator().manual_seed(0)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act = env.action_spec
    low, high = act.space.low, act.space.high

    def obs():
        return torch.randn(size, obs_dim, generator=g)

    action = low + (high - low) * torch.rand(size, act.shape[-1], generator=g)
    done = torch.rand(size, 1, generator=g) < 0.02
    return TensorDict(
        {
            "observation": obs(),
            "action": action,
            "next": {
                "observation": obs(),
                "reward": torch.randn(size, 1, generator=g),
                "done": done,
                "terminated": done.clone(),
                "truncated": torch.zeros_like(done),
            },
        },
        batch_size=[size],
    )


def update(agent, batch):
    """One update as the loop runs it (K = 1): the seed's noise drawn, then the step."""
    noise = agent.draw_noise(1, batch.shape[0])
    return agent.update([batch], [None if noise is None else noise[0]])


def agent_and_batch(algo: str, env_name: str, batch: int, extra=()):
    """The algorithm built from its Hydra config as a run builds it (K = 1, cpu) on the env's
    shapes, and a random batch of ``batch`` transitions of those shapes."""
    import torch
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from sacrl.app import config_dir
    from sacrl.envs import make_env

    torch.manual_seed(0)
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={algo}", f"env={env_name}", *extra])
    env = make_env(cfg.env, seed=0)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    return agent, random_batch(env, batch)


def one(algo: str, env_name: str, threads: int, batch: int, updates: int, extra) -> dict:
    import torch

    torch.set_num_threads(threads)
    agent, data = agent_and_batch(algo, env_name, batch, extra)
    t0 = time.perf_counter()
    update(agent, data)  # the first call pays the lazy set-up
    first = time.perf_counter() - t0
    for _ in range(20):
        update(agent, data)
    t0 = time.perf_counter()
    for _ in range(updates):
        out = update(agent, data)
    float(next(iter(out.values())))  # nothing left queued
    rate = updates / (time.perf_counter() - t0)
    return {"updates_per_s": rate, "first_call_s": first}


def measure(algo: str, env: str, args) -> dict:
    cmd = [sys.executable, __file__, "--one", "--algos", algo, "--envs", env]
    cmd += ["--threads", str(args.threads), "--batch", str(args.batch)]
    cmd += ["--updates", str(args.updates), "--", *args.extra]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--algos", nargs="+", default=["sac", "sac_v", "td3"])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--updates", type=int, default=500)
    p.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--name", default="update_rate")
    p.add_argument("extra", nargs="*", help="sacrl overrides, after --")
    args = p.parse_args()
    if args.one:
        res = one(args.algos[0], args.envs[0], args.threads, args.batch, args.updates, args.extra)
        print(json.dumps(res))
        return
    rows = []
    for env in args.envs:
        for algo in args.algos:
            runs = [measure(algo, env, args) for _ in range(args.repeats)]
            row = {
                "env": env,
                "algo": algo,
                "updates_per_s": [r["updates_per_s"] for r in runs],
                "first_call_s": [r["first_call_s"] for r in runs],
                "median_updates_per_s": statistics.median(r["updates_per_s"] for r in runs),
                "median_first_call_s": statistics.median(r["first_call_s"] for r in runs),
            }
            rows.append(row)
            print(
                f"{env} {algo}: {row['median_updates_per_s']:.1f} updates/s "
                f"(first call {row['median_first_call_s']:.2f} s)",
                flush=True,
            )
    write(rows, args)


def write(rows: list[dict], args) -> None:
    command = "python bench/update_rate.py " + " ".join(sys.argv[1:])
    meta = {
        "command": command,
        "threads": args.threads,
        "batch": args.batch,
        "updates": args.updates,
        "repeats": args.repeats,
        "extra": args.extra,
        "date": time.strftime("%Y-%m-%d"),
    }
    lines = [
        f"Batch {args.batch}, each algo's default networks unless overridden, torch threads "
        f"{args.threads}, {args.updates} timed updates after 21 untimed, median of "
        f"{args.repeats} fresh processes.",
        "",
        "| env | algo | updates/s | first call (s) |",
        "|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['algo']} | {r['median_updates_per_s']:.1f} | "
            f"{r['median_first_call_s']:.2f} |"
        )
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
