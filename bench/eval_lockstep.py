"""The evaluation's episodes side by side against one after another, in one process.

``sacrl.evaluation.evaluate`` runs its episodes side by side where the env has a
``step_many`` (Reacher, Ant, the 3-leg Ant, stairs) and the policy a ``deterministic_rows``
(sac, sac_v, td3): one env per episode, started where the sequential evaluation starts it,
one policy forward over the live episodes and one ``step_many`` call per step
(``lockstep_episodes``). Here the two ways take turns on the same policy, env and seed:
``sequential`` is the same call with ``lockstep_episodes`` declining. ``identical``: every
repeat's statistics equal with ``==`` (the tests check it too, tests/test_direct_eval.py).

    python bench/eval_lockstep.py --envs reacher ant --algos sac td3 --repeats 5
"""

from __future__ import annotations

import statistics
import sys
import time

from _common import host, write_results  # bench/, the script's own folder
from eval_rate import arguments, env_and_policy

from sacrl import evaluation


def one_evaluation(env, policy, episodes: int, way: str) -> tuple[float, dict]:
    """Seconds and statistics of one evaluation, side by side or one after another."""
    saved = evaluation.lockstep_episodes
    if way == "sequential":
        evaluation.lockstep_episodes = lambda *a: None
    try:
        start = time.perf_counter()
        stats = evaluation.evaluate(env, policy, episodes, seed=7)
        return time.perf_counter() - start, stats
    finally:
        evaluation.lockstep_episodes = saved


def main() -> None:
    args = arguments(__doc__, "eval_lockstep")
    rows, start = [], time.time()
    for env_name in args.envs:
        for algo in args.algos:
            env, policy = env_and_policy(env_name, algo)
            one_evaluation(env, policy, args.episodes, "lockstep")  # builds the env copies
            ms = {"sequential": [], "lockstep": []}
            identical = True
            for repeat in range(args.repeats):
                order = ("sequential", "lockstep")[:: 1 if repeat % 2 == 0 else -1]
                got = {}
                for way in order:
                    seconds, got[way] = one_evaluation(env, policy, args.episodes, way)
                    steps = got[way]["eval/length_mean"] * args.episodes
                    ms[way].append(1000 * seconds / steps)
                identical &= got["sequential"] == got["lockstep"]
            seq, lock = (statistics.median(ms[w]) for w in ("sequential", "lockstep"))
            rows.append({"env": env_name, "algo": algo, "steps": steps, **ms,
                         "median_sequential": seq, "median_lockstep": lock,
                         "identical": identical, "stats": got})  # fmt: skip
            print(f"{env_name} {algo}: {seq:.3f} -> {lock:.3f} ms/step, identical {identical}")
    meta = {"command": "python bench/eval_lockstep.py " + " ".join(sys.argv[1:]),
            "host": host(), "threads": args.threads, "episodes": args.episodes,
            "repeats": args.repeats, "window_s": round(time.time() - start),
            "date": time.strftime("%Y-%m-%d %H:%M")}  # fmt: skip
    h = meta["host"]
    lines = [
        f"Host: {h['cpu']}, {h['cores']} cores; torch threads {args.threads}; {meta['date']}, "
        f"{meta['window_s']} s. Beside it: {args.note or 'not recorded'}.",
        "",
        f"Milliseconds per evaluation step, {args.episodes} deterministic episodes (seed 7), "
        "each algo's default networks at their initial weights (the envs of the episodes "
        "built before the timing); the two ways alternate "
        f"within each of {args.repeats} repeats; medians. identical: every repeat's "
        "statistics (mean, std, min, max return, mean length) equal with ==.",
        "",
        "| env | algo | steps | sequential (evaluate) | lockstep | lockstep / sequential "
        "| identical |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['algo']} | {r['steps']:.0f} | {r['median_sequential']:.3f} | "
            f"{r['median_lockstep']:.3f} | {r['median_lockstep'] / r['median_sequential']:.2f} "
            f"| {'yes' if r['identical'] else 'no'} |"
        )
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
