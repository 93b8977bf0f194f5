"""K SAC (or TD3) seeds in one process (``runtime.seeds_per_process=K``) against K processes.

The same seed grid two ways on the same cores: one ``python -m sacrl runtime.seeds_per_process=K``
with all the machine's threads, and K ``python -m sacrl seed=i`` started together, each
with the cores split between them (at least one thread), as a joblib grid would run them.
Batch 256, 256-256 networks, one update per frame, evaluation off, a replay buffer the size
of the budget. Two numbers per cell, both total env frames per second over all K seeds:

- end to end: K x total_frames over the wall time from launch until the last process
  exits (start-up, env building and the random warm-up included: what a grid costs);
- learning phase: the sum over seeds of each seed's frames per second after the warm-up
  (from its metrics.csv), i.e. the steady rate once every seed is updating.

    python bench/seeds_per_process.py --envs reacher ant --ks 1 2 4 8
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def overrides(algo: str, env: str, warmup: int, frames: int, threads: int) -> list[str]:
    total = warmup + frames
    return [
        f"algo={algo}",
        f"env={env}",
        f"runtime.threads={threads}",
        "progress=false",
        f"offpolicy.init_random_frames={warmup}",
        f"total_frames={total}",
        f"offpolicy.buffer_size={total}",
        "offpolicy.batch_size=256",
        "algo.hidden_sizes=[256,256]",
        "offpolicy.utd_ratio=1",
        "eval.every=0",
        "ckpt_every=0",
        "offpolicy.log_every=50",  # a row per collected batch: warm-up and budget end are rows
    ]


def learning_rate(folder: Path, warmup: int) -> float:
    """Frames per second of one seed after its warm-up, from its metrics.csv."""
    with open(folder / "metrics.csv") as f:
        rows = [r for r in csv.DictReader(f) if int(r["frames"]) >= warmup]
    first, last = rows[0], rows[-1]
    frames = int(last["frames"]) - int(first["frames"])
    return frames / (float(last["wall_s"]) - float(first["wall_s"]))


def launch(args_list: list[list[str]]) -> float:
    """Start every command at once; the wall time until the last one exits."""
    start = time.perf_counter()
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "sacrl", *a],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for a in args_list
    ]
    for proc in procs:
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"a run failed:\n{err[-3000:]}")
    return time.perf_counter() - start


def one_process(env: str, k: int, args) -> dict:
    with tempfile.TemporaryDirectory() as d:
        base = overrides(args.algo, env, args.warmup, args.frames, args.cores)
        run = [*base, f"runtime.seeds_per_process={k}", f"hydra.run.dir={d}"]
        wall = launch([run])
        folders = [Path(d) / f"seed{s}" for s in range(k)] if k > 1 else [Path(d)]
        rates = [learning_rate(f, args.warmup) for f in folders]
    # The seeds of a group share one clock: the group's rate is K x one seed's.
    return {"end_to_end": k * (args.warmup + args.frames) / wall, "learning": sum(rates)}


def separate(env: str, k: int, args) -> dict:
    threads = max(1, args.cores // k)
    with tempfile.TemporaryDirectory() as d:
        base = overrides(args.algo, env, args.warmup, args.frames, threads)
        runs = [[*base, f"seed={s}", f"hydra.run.dir={d}/{s}"] for s in range(k)]
        wall = launch(runs)
        rates = [learning_rate(Path(d) / str(s), args.warmup) for s in range(k)]
    return {"end_to_end": k * (args.warmup + args.frames) / wall, "learning": sum(rates)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--ks", type=int, nargs="+", default=[1, 2, 4, 8])
    p.add_argument("--warmup", type=int, default=500)
    p.add_argument("--frames", type=int, default=1000, help="frames after the warm-up")
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--cores", type=int, default=len(os.sched_getaffinity(0)))
    p.add_argument("--algo", choices=["sac", "td3"], default="sac")
    p.add_argument("--name", default="seeds_per_process")
    args = p.parse_args()
    table = []
    for env in args.envs:
        for k in args.ks:
            cells = {"one process": [], "separate": []}
            for _ in range(args.repeats):  # alternate the two ways, so drift hits both
                cells["one process"].append(one_process(env, k, args))
                if k > 1:
                    cells["separate"].append(separate(env, k, args))
            row = {"env": env, "k": k, "runs": cells}
            for way, runs in cells.items():
                for key in ("end_to_end", "learning"):
                    row[f"{way}/{key}"] = statistics.median(r[key] for r in runs) if runs else None
            table.append(row)
            print(json.dumps({x: y for x, y in row.items() if x != "runs"}), flush=True)
            write(table, args)


def write(table: list[dict], args) -> None:
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(
        json.dumps({"args": vars(args), "table": table}, indent=1)
    )
    cmd = (
        f"python bench/seeds_per_process.py --envs {' '.join(args.envs)} --ks "
        f"{' '.join(map(str, args.ks))} --warmup {args.warmup} --frames {args.frames} "
        f"--repeats {args.repeats}"
        + (f" --algo {args.algo} --name {args.name}" if args.algo != "sac" else "")
    )
    lines = [
        f"# K {args.algo.upper()} seeds in one process against K separate processes",
        "",
        f"`{cmd}` on {args.cores} cores; medians of {args.repeats} run(s) per cell.",
        "",
        "Total env frames per second over all K seeds. End to end: K x "
        f"{args.warmup + args.frames} frames over the wall time from launch to the last "
        f"exit (start-up and the {args.warmup}-frame random warm-up included). Learning: "
        "the summed frames/s of the seeds after the warm-up. K = 1 is one lone run "
        f"with {args.cores} threads; K separate processes get max(1, {args.cores} // K) "
        "threads each.",
        "",
        "| env | K | one process: end to end | K processes: end to end | ratio "
        "| one process: learning | K processes: learning | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in table:
        cells = []
        for key in ("end_to_end", "learning"):
            mine, theirs = row[f"one process/{key}"], row[f"separate/{key}"]
            ratio = f"{mine / theirs:.2f}x" if theirs else "-"
            cells += [f"{mine:.1f}", f"{theirs:.1f}" if theirs else "-", ratio]
        lines.append(f"| {row['env']} | {row['k']} | " + " | ".join(cells) + " |")
    (RESULTS / f"{args.name}.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
