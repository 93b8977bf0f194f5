"""What the evaluation helper saves (``runtime.eval_helper``): one evaluation with its episodes
in one process against the same evaluation shared with the helper process
(``sacrl.evaluation.helper``), alternated in one process on the same policy, env and seed.
Both give the same numbers (checked every round here, and in the tests); this measures
seconds per evaluation. The loop's process runs at ``--threads`` (2: a run on both cores,
where ``runtime.eval_helper=auto`` starts the helper); the evaluation's forwards run on one
thread in either process.

    python bench/eval_split.py --envs reacher ant --algos sac td3 --repeats 6 --threads 2
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from _common import host, sacrl_config, write_results  # bench/, the script's own folder


def arguments() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--algos", nargs="+", default=["sac", "td3"])
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--name", default="eval_split")
    p.add_argument("--note", default="", help="what else ran on the host")
    return p.parse_args()


def env_and_policy(env_name: str, algo: str):
    """The eval env and the policy a run's evaluation gets: the algo's default networks at
    their initial weights (seed 0)."""
    import torch
    from hydra.utils import instantiate

    from sacrl.algos import SeedView
    from sacrl.envs import make_env

    cfg = sacrl_config([f"algo={algo}", f"env={env_name}"])
    env = make_env(cfg.env, seed=0)
    torch.manual_seed(0)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    return env, SeedView(agent, 0).policy


def timed(env, policy, episodes: int, helper) -> tuple[float, dict]:
    from sacrl.evaluation import evaluate

    start = time.perf_counter()
    stats = evaluate(env, policy, episodes, seed=7, helper=helper)
    return time.perf_counter() - start, stats


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    import torch

    from sacrl.evaluation.helper import EpisodeHelper

    args = arguments()
    torch.set_num_threads(args.threads)
    helper, start = EpisodeHelper(), time.time()
    while not helper.ready():
        time.sleep(0.05)
    rows = []
    try:
        for env_name in args.envs:
            for algo in args.algos:
                env, policy = env_and_policy(env_name, algo)
                timed(env, policy, args.episodes, helper)  # the helper's env copies made
                seconds = {"one": [], "split": []}
                for repeat in range(args.repeats):
                    order = ("one", "split") if repeat % 2 == 0 else ("split", "one")
                    stats = {}
                    for way in order:
                        s, stats[way] = timed(env, policy, args.episodes,
                                              helper if way == "split" else None)  # fmt: skip
                        seconds[way].append(s)
                    if stats["one"] != stats["split"]:
                        raise SystemExit(f"{env_name} {algo}: the split evaluation differs")
                ratios = [o / s for o, s in zip(seconds["one"], seconds["split"], strict=True)]
                rows.append({
                    "env": env_name, "algo": algo, "episodes": args.episodes,
                    "length_mean": stats["one"]["eval/length_mean"],
                    "one_s": statistics.median(seconds["one"]),
                    "split_s": statistics.median(seconds["split"]),
                    "speedup": statistics.median(ratios), "rounds": ratios,
                    "seconds": seconds,
                })  # fmt: skip
                print(rows[-1], flush=True)
        child_mib = rss_mib(helper.proc.pid)
    finally:
        helper.close()
    meta = {
        "command": "python " + " ".join(sys.argv),
        "host": host(),
        "threads": args.threads,
        "note": args.note,
        "helper_rss_mib": child_mib,
        "minutes": (time.time() - start) / 60,
    }
    h = meta["host"]
    body = [
        f"Host: {h['cpu']}, {h['cores']} cores; the loop's process at {args.threads} torch "
        f"threads; {time.strftime('%Y-%m-%d %H:%M')}, {meta['minutes']:.1f} min. "
        f"{args.note}".strip(),
        "",
        f"One evaluation of {args.episodes} episodes (the algo's default networks at their "
        "initial weights, seed 7), its episodes in this process alone (`one`) or the last "
        f"{args.episodes // 2} in the helper process (`split`), alternated, {args.repeats} "
        "rounds; every round's statistics equal. Medians; speedup = the median of the rounds' "
        "one / split.",
        "",
        "| env | algo | mean length | one (s) | split (s) | speedup | rounds |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        each = ", ".join(f"{x:.2f}" for x in r["rounds"])
        body.append(
            f"| {r['env']} | {r['algo']} | {r['length_mean']:.0f} | {r['one_s']:.3f} | "
            f"{r['split_s']:.3f} | {r['speedup']:.2f} | {each} |"
        )
    body += ["", f"The helper process held {child_mib:.0f} MiB (resident) at the end."]
    write_results(args.name, meta, rows, body)


if __name__ == "__main__":
    main()
