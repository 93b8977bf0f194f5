"""Report 002 on sacrl: TD3 and SAC on ``drake_reach`` against a random policy.

TD3 runs ``+experiment=drake_td3`` (report 002's Table I); SAC runs the same budget and
loop settings with its own defaults. At the end: success rate and mean final distance over
the last evaluation (20 deterministic episodes), and env frames per second of training.
The report's TD3 ended at a mean distance of 0.37 m and never reached the goal.

    python bench/drake_reach.py --seeds 0 1
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import torch

RESULTS = Path(__file__).parent / "results"


def compose(*overrides: str):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from sacrl.app import config_dir

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return hydra_compose("config", overrides=["+experiment=drake_td3", *overrides])


def train_run(algo: str, seed: int) -> dict:
    from sacrl.run import train

    common = [f"seed={seed}", "threads=1", "progress=false", "ckpt_every=0"]
    # The experiment's algo block is TD3's; SAC keeps its own defaults and drops TD3's keys.
    sac = ["algo=sac", "algo.lr=3e-4", "algo.hidden_sizes=[256,256]"] + [
        f"~algo.{k}" for k in ("exploration_noise", "policy_noise", "noise_clip", "policy_delay")
    ]
    cfg = compose(*common, *(sac if algo == "sac" else []))
    with tempfile.TemporaryDirectory() as run_dir:
        start = time.perf_counter()
        train(cfg, run_dir)
        wall = time.perf_counter() - start
        with open(Path(run_dir) / "metrics.csv") as f:
            rows = list(csv.DictReader(f))
    evals = [r for r in rows if r.get("eval/return_mean")]
    last = evals[-1]
    return {
        "algo": algo,
        "seed": seed,
        "success": float(last["eval/is_success"]),
        "distance": float(last["eval/distance"]),
        "return": float(last["eval/return_mean"]),
        "fps": int(rows[-1]["frames"]) / float(rows[-1]["wall_s"]),
        "wall_s": wall,
        "curve": [
            (int(r["frames"]), float(r["eval/is_success"]), float(r["eval/distance"]))
            for r in evals
        ],
    }


def random_policy(seed: int, episodes: int = 20) -> dict:
    from torchrl.envs.utils import RandomPolicy

    from sacrl.envs import make_env
    from sacrl.evaluation import evaluate

    cfg = compose(f"seed={seed}")
    env = make_env(cfg.env, seed=seed)
    stats = evaluate(env, RandomPolicy(env.action_spec), episodes, seed + 10_000, cfg.env.info_keys)
    return {
        "algo": "random",
        "seed": seed,
        "success": stats["eval/is_success"],
        "distance": stats["eval/distance"],
        "return": stats["eval/return_mean"],
    }


def _mean(runs: list[dict], key: str) -> float:
    return statistics.mean(r[key] for r in runs)


def env_steps_per_second(steps: int = 750) -> dict:
    """Random actions through the TorchRL env (resets included) and through gymnasium."""
    import gymnasium as gym

    from sacrl.envs import make_env

    env = make_env(compose().env, seed=0)
    start = time.perf_counter()
    env.rollout(steps, break_when_any_done=False)
    wrapped = steps / (time.perf_counter() - start)
    raw_env = gym.make("sacrl/DrakeReach-v0")
    raw_env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        if any(raw_env.step(raw_env.action_space.sample())[2:4]):
            raw_env.reset()
    return {"torchrl": wrapped, "gymnasium": steps / (time.perf_counter() - start)}


def table(results: list[dict]) -> str:
    lines = [
        "# Report 002 on sacrl: the Drake arm reach",
        "",
        "`python bench/drake_reach.py --seeds " + " ".join(sys.argv[2:]) + "`",
        "",
        "Last evaluation: 20 deterministic episodes on a separate env (random policy: the "
        "same 20 start states). Report 002's TD3: mean final distance 0.37 m, no success.",
        "Training frames per second: one torch thread, on the 2-core dev machine.",
        "",
        "| policy | seeds | success rate | final distance (m) | eval return | train frames/s |",
        "|---|---|---|---|---|---|",
    ]
    for algo in ("random", "td3", "sac"):
        mine = [r for r in results if r["algo"] == algo]
        if not mine:
            continue
        fps = f"{_mean(mine, 'fps'):.0f}" if "fps" in mine[0] else "-"
        lines.append(
            f"| {algo} | {len(mine)} | {_mean(mine, 'success'):.2f} | "
            f"{_mean(mine, 'distance'):.3f} | "
            f"{_mean(mine, 'return'):.2f} | {fps} |"
        )
    lines += ["", "Per seed:", ""]
    lines += [
        f"- {r['algo']} seed {r['seed']}: success {r['success']:.2f}, distance "
        f"{r['distance']:.3f} m"
        + (f", curve (frames, success, distance) {r['curve']}" if "curve" in r else "")
        for r in results
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--algos", nargs="+", default=["td3", "sac"])
    p.add_argument("--env-rate", action="store_true", help="only measure env steps/s")
    args = p.parse_args()
    torch.set_num_threads(1)
    if args.env_rate:
        print(json.dumps(env_steps_per_second()))
        return
    results = [random_policy(s) for s in args.seeds]
    for algo in args.algos:
        for seed in args.seeds:
            results.append(train_run(algo, seed))
            print(json.dumps({k: v for k, v in results[-1].items() if k != "curve"}), flush=True)
            RESULTS.mkdir(exist_ok=True)
            (RESULTS / "drake_reach.json").write_text(json.dumps(results, indent=1))
            (RESULTS / "drake_reach.md").write_text(table(results))
    print(table(results))


if __name__ == "__main__":
    main()
