"""What one evaluation costs: ``sacrl.evaluation.evaluate`` stepping make_env's gymnasium env
directly against the same evaluation through TorchRL's ``env.rollout`` (the path before),
alternated in one process on the same policy, env and seed. Both give the same numbers
(tests/test_direct_eval.py); this measures milliseconds per evaluation step. The direct
path runs the episodes side by side where it can (``lockstep_episodes``); eval_lockstep.py
sets that against one episode after another.

    python bench/eval_rate.py --envs reacher ant --algos sac td3 --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import torch
from _common import host, write_results  # bench/, the script's own folder
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from sacrl import evaluation
from sacrl.algos import SeedView
from sacrl.app import config_dir
from sacrl.envs import make_env


def one_evaluation(env, policy, episodes: int, direct: bool) -> tuple[float, int, dict]:
    """Seconds, env steps and statistics of one evaluation by the chosen path."""
    chosen = evaluation.steps_directly if direct else (lambda env, policy: False)
    saved, evaluation.steps_directly = evaluation.steps_directly, chosen
    try:
        start = time.perf_counter()
        stats = evaluation.evaluate(env, policy, episodes, seed=7)
        seconds = time.perf_counter() - start
    finally:
        evaluation.steps_directly = saved
    return seconds, round(stats["eval/length_mean"] * episodes), stats


def arguments(doc: str, name: str) -> argparse.Namespace:
    """The settings of an evaluation-cost measurement (here and in eval_lockstep.py)."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--algos", nargs="+", default=["sac", "td3"])
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--name", default=name)
    p.add_argument("--note", default="", help="what else ran on the host")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    return args


def env_and_policy(env_name: str, algo: str):
    """The eval env and the policy a run's evaluation gets: the algo's default networks at
    their initial weights (seed 0)."""
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={algo}", f"env={env_name}"])
    env = make_env(cfg.env, seed=0)
    torch.manual_seed(0)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    return env, SeedView(agent, 0).policy


def main() -> None:
    args = arguments(__doc__, "eval_rate")
    rows, start = [], time.time()
    for env_name in args.envs:
        for algo in args.algos:
            env, policy = env_and_policy(env_name, algo)
            ms = {"rollout": [], "direct": []}
            for repeat in range(args.repeats):
                order = ("rollout", "direct") if repeat % 2 == 0 else ("direct", "rollout")
                results = {}
                for path in order:
                    seconds, steps, stats = one_evaluation(env, policy, args.episodes,
                                                           path == "direct")  # fmt: skip
                    ms[path].append(1000 * seconds / steps)
                    results[path] = stats
                if results["direct"] != results["rollout"]:
                    sys.exit(f"{env_name} {algo}: the two paths disagree: {results}")
            rollout, direct = statistics.median(ms["rollout"]), statistics.median(ms["direct"])
            rows.append({"env": env_name, "algo": algo, "steps": steps, "ms_rollout": ms["rollout"],
                         "ms_direct": ms["direct"], "median_rollout": rollout,
                         "median_direct": direct, "speedup": rollout / direct})  # fmt: skip
            print(f"{env_name} {algo}: {rollout:.3f} ms/step, direct {direct:.3f}", flush=True)
    command = "python bench/eval_rate.py " + " ".join(sys.argv[1:])
    meta = {"command": command, "host": host(),
            "threads": args.threads, "episodes": args.episodes, "repeats": args.repeats,
            "window_s": round(time.time() - start),
            "date": time.strftime("%Y-%m-%d %H:%M")}  # fmt: skip
    body = [
        f"Milliseconds per evaluation step: {args.episodes} deterministic episodes on the "
        f"eval env (seed 7), each algo's default networks at their initial weights, torch "
        f"threads {args.threads}; the two paths alternate within each of {args.repeats} "
        f"repeats (order swapped every repeat) and gave equal statistics every time; medians.",
        f"Host: {meta['host']['cpu']} ({meta['host']['cores']} cores), {meta['date']}, "
        f"{meta['window_s']} s. {args.note}",
        "",
        "| env | algo | steps per evaluation | TorchRL rollout (ms/step) | direct (ms/step) "
        "| speedup |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        body.append(f"| {r['env']} | {r['algo']} | {r['steps']} | {r['median_rollout']:.3f} | "
                    f"{r['median_direct']:.3f} | {r['speedup']:.2f}x |")  # fmt: skip
    write_results(args.name, meta, rows, body)


if __name__ == "__main__":
    main()
