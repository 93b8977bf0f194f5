"""The evaluation's side-by-side episodes with their physics on one thread and on several.

``sacrl.evaluation.evaluate`` steps its episodes side by side with one ``step_many`` call a
step (``lockstep_episodes``); ``envs.batched.each_env`` spreads that call's physics over
``set_physics_threads(n)`` threads (a run sets n to its ``threads``; MuJoCo's ``mj_step``
releases the GIL). Here one thread and ``--physics`` threads take turns on the same policy,
env and seed, in one process: milliseconds per evaluation step, and ``identical``: every
repeat's statistics equal with ``==``.

    python bench/eval_physics_threads.py --envs ant stairs --algos td3 --threads 2 --physics 2
"""

from __future__ import annotations

import statistics
import sys
import time

from _common import host, write_results  # bench/, the script's own folder
from eval_rate import arguments, env_and_policy

from sacrl import evaluation
from sacrl.envs import batched


def one_evaluation(env, policy, episodes: int, threads: int) -> tuple[float, dict]:
    """Seconds and statistics of one evaluation, its physics on ``threads`` threads."""
    batched.set_physics_threads(threads)
    start = time.perf_counter()
    stats = evaluation.evaluate(env, policy, episodes, seed=7)
    return time.perf_counter() - start, stats


def main() -> None:
    args = arguments(__doc__, "eval_physics_threads", physics=True)
    ways = (1, args.physics)
    rows, start = [], time.time()
    for env_name in args.envs:
        for algo in args.algos:
            env, policy = env_and_policy(env_name, algo)
            one_evaluation(env, policy, args.episodes, 1)  # builds the env copies
            ms: dict[int, list[float]] = {w: [] for w in ways}
            identical = True
            for repeat in range(args.repeats):
                got = {}
                for way in ways[:: 1 if repeat % 2 == 0 else -1]:
                    seconds, got[way] = one_evaluation(env, policy, args.episodes, way)
                    steps = got[way]["eval/length_mean"] * args.episodes
                    ms[way].append(1000 * seconds / steps)
                identical &= got[ways[0]] == got[ways[1]]
            one, many = (statistics.median(ms[w]) for w in ways)
            rows.append({"env": env_name, "algo": algo, "steps": steps,
                         "ms": {str(w): v for w, v in ms.items()}, "median_one": one,
                         "median_many": many, "identical": identical})  # fmt: skip
            print(f"{env_name} {algo}: {one:.3f} -> {many:.3f} ms/step, identical {identical}")
    meta = {"command": "python bench/eval_physics_threads.py " + " ".join(sys.argv[1:]),
            "host": host(), "threads": args.threads, "physics": args.physics,
            "episodes": args.episodes, "repeats": args.repeats,
            "window_s": round(time.time() - start),
            "date": time.strftime("%Y-%m-%d %H:%M")}  # fmt: skip
    h = meta["host"]
    lines = [
        f"Host: {h['cpu']}, {h['cores']} cores; torch threads {args.threads}; {meta['date']}, "
        f"{meta['window_s']} s. Beside it: {args.note or 'not recorded'}.",
        "",
        f"Milliseconds per evaluation step, {args.episodes} deterministic episodes side by "
        "side (seed 7), each algo's default networks at their initial weights; physics on "
        f"1 and on {args.physics} threads, alternating within each of {args.repeats} "
        "repeats; medians. identical: every repeat's statistics equal with ==.",
        "",
        f"| env | algo | steps | 1 thread | {args.physics} threads | ratio | identical |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['algo']} | {r['steps']:.0f} | {r['median_one']:.3f} | "
            f"{r['median_many']:.3f} | {r['median_many'] / r['median_one']:.2f} "
            f"| {'yes' if r['identical'] else 'no'} |"
        )
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
