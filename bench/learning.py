"""Learning curves on Reacher-v5: sacrl's sac, sac_v, td3 against Stable-Baselines3 SAC/TD3.

Matching settings: 256-256 (TD3 400-300), batch 256, lr 3e-4 (TD3 1e-3), one update after
every frame (sacrl's ``offpolicy.frames_per_batch=1``, SB3's ``train_freq=1``), the same 1,000
uniform-random warm-up frames, deterministic evaluation every 5,000
frames over 10 episodes on a separate env. Each (tool, algo, seed) is one subprocess with
one torch thread; finished curves are kept under bench/results/learning/ and skipped on the
next call, so the grid can be filled over several sessions. ``--summary`` writes the table.

    python bench/learning.py --jobs 2                # run what is missing, then summarise
    python bench/learning.py --summary               # the table from what is there
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
# sacrl's run folders are kept (outside git) so `python -m sacrl.report outputs/learning`
# can turn the same grid into a report.
RUN_DIRS = Path(__file__).resolve().parents[1] / "outputs" / "learning"
CURVES = RESULTS / "learning"
# sacrl's curves from before the speed work of issue 8 (session 2's code, commit 01e8f53),
# kept to check that the fused updates lost no learning.
BEFORE = RESULTS / "learning_before"
FRAMES, EVERY, EPISODES, WARMUP = 50_000, 5_000, 10, 1_000
RUNS = [
    ("sacrl", "sac"),
    ("sacrl", "sac_v"),
    ("sacrl", "sac_v_rs5"),
    ("sacrl", "td3"),
    ("sacrl", "sac_fpb1"),
    ("sacrl", "td3_fpb1"),
    ("sb3", "sac"),
    ("sb3", "td3"),
]
# Labels that are an algo with settings (sac_bf16, issue 8's bf16 row in learning.md, went
# with algo.precision in issue 39).
# sac_fpb1: an update after every frame, as Stable-Baselines3 does (train_freq=1), against
# sacrl's default of 50 frames, then 50 updates (issue 3).
VARIANTS = {
    "sac_fpb1": ["algo=sac", "offpolicy.frames_per_batch=1"],
    "td3_fpb1": ["algo=td3", "offpolicy.frames_per_batch=1"],
    # Report 000's preset (+experiment=reacher_sac_v) scales rewards by 5 (alpha 1/5 in
    # effect); the plain sac_v row runs the algo's default, reward_scale 1 (alpha 1).
    "sac_v_rs5": ["algo=sac_v", "algo.reward_scale=5"],
}
POINTS = (10_000, 25_000, 50_000)
# The rows that issue 3's targets compare with Stable-Baselines3: the ones whose settings
# match SB3's (an update after every frame). The plain sac/td3 rows are sacrl's default
# collection (50 frames, then 50 updates); they stay in the table.
MATCHING = {"sac": "sac_fpb1", "td3": "td3_fpb1"}


def sb3_curve(algo: str, seed: int, frames: int) -> list[tuple[int, float]]:
    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.noise import NormalActionNoise

    eval_env = gym.make("Reacher-v5")
    eval_env.reset(seed=seed + 10_000)
    curve = []

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % EVERY == 0:
                mean, _ = evaluate_policy(self.model, eval_env, EPISODES, deterministic=True)
                curve.append((self.num_timesteps, float(mean)))
            return True

    env = gym.make("Reacher-v5")
    if algo == "sac":
        model = SAC(
            "MlpPolicy",
            env,
            learning_starts=WARMUP,
            batch_size=256,
            seed=seed,
            policy_kwargs={"net_arch": [256, 256]},
            device="cpu",
        )
    else:
        noise = NormalActionNoise(np.zeros(2), 0.1 * np.ones(2))
        model = TD3(
            "MlpPolicy",
            env,
            learning_starts=WARMUP,
            batch_size=256,
            seed=seed,
            learning_rate=1e-3,
            action_noise=noise,
            device="cpu",
            policy_kwargs={"net_arch": [400, 300]},
        )
    model.learn(total_timesteps=frames, callback=Evaluate())
    return curve


def sacrl_curve(algo: str, seed: int, frames: int) -> list[tuple[int, float]]:
    import csv
    import shutil

    from hydra import compose, initialize_config_dir

    from sacrl.app import config_dir
    from sacrl.run import train

    overrides = [
        *VARIANTS.get(algo, [f"algo={algo}"]),
        "env=reacher",
        f"seed={seed}",
        "runtime.threads=1",
        "progress=false",
        f"total_frames={frames}",
        f"offpolicy.init_random_frames={WARMUP}",
        "offpolicy.batch_size=256",
        f"eval.every={EVERY}",
        f"eval.episodes={EPISODES}",
        "ckpt_every=0",
    ]
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    run_dir = RUN_DIRS / f"{algo}_seed{seed}"
    shutil.rmtree(run_dir, ignore_errors=True)  # a half-finished earlier attempt
    train(cfg, str(run_dir))
    with open(run_dir / "metrics.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["eval/return_mean"]]
    return [(int(r["frames"]), float(r["eval/return_mean"])) for r in rows]


def child(tool: str, algo: str, seed: int, frames: int) -> None:
    import torch

    torch.set_num_threads(1)
    start = time.perf_counter()
    curve = (sb3_curve if tool == "sb3" else sacrl_curve)(algo, seed, frames)
    out = {
        "tool": tool,
        "algo": algo,
        "seed": seed,
        "frames": frames,
        "curve": curve,
        "wall_s": time.perf_counter() - start,
    }
    CURVES.mkdir(parents=True, exist_ok=True)
    (CURVES / f"{tool}_{algo}_{seed}.json").write_text(json.dumps(out))


def launch(job: tuple[str, str, int], frames: int) -> str:
    tool, algo, seed = job
    cmd = [sys.executable, __file__, "--child", tool, algo, str(seed), "--frames", str(frames)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    status = "ok" if proc.returncode == 0 else f"failed: {proc.stderr[-2000:]}"
    print(f"{tool} {algo} seed {seed}: {status}", flush=True)
    return status


def load(folder: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]


def table(runs: list[dict]) -> list[str]:
    lines = [
        "| tool | algo | seeds | "
        + " | ".join(f"{p // 1000}k" for p in POINTS)
        + " | wall s (median) |",
        "|---" * (4 + len(POINTS)) + "|",
    ]
    for tool, algo in RUNS:
        mine = [r for r in runs if r["tool"] == tool and r["algo"] == algo]
        if not mine:
            continue
        cells = []
        for point in POINTS:
            vals = values_at(mine, point)
            sd = statistics.pstdev(vals) if len(vals) > 1 else 0.0
            cells.append(f"{statistics.mean(vals):.2f} +- {sd:.2f}" if vals else "-")
        wall = statistics.median(r["wall_s"] for r in mine)
        lines.append(f"| {tool} | {algo} | {len(mine)} | " + " | ".join(cells) + f" | {wall:.0f} |")
    return lines


def values_at(runs: list[dict], point: int) -> list[float]:
    vals = [dict(map(tuple, r["curve"])).get(point) for r in runs]
    return [v for v in vals if v is not None]


def before_after(now: list[dict], before: list[dict]) -> list[str]:
    """sacrl now against the same seeds before the speed work: the difference of means
    and its standard error (Welch), so "within noise" is a number, not a word."""
    lines = [
        "| algo | point | before | now | now - before | s.e. | within 2 s.e. |",
        "|---|---|---|---|---|---|---|",
    ]
    for algo in ("sac", "sac_v", "td3"):
        a = [r for r in now if r["tool"] == "sacrl" and r["algo"] == algo]
        b = [r for r in before if r["algo"] == algo]
        if not a or not b:
            continue
        for point in POINTS:
            va, vb = values_at(a, point), values_at(b, point)
            if len(va) < 2 or len(vb) < 2:
                continue
            diff = statistics.mean(va) - statistics.mean(vb)
            se = (statistics.variance(va) / len(va) + statistics.variance(vb) / len(vb)) ** 0.5
            lines.append(
                f"| {algo} | {point // 1000}k | {statistics.mean(vb):.2f} (n={len(vb)}) | "
                f"{statistics.mean(va):.2f} (n={len(va)}) | {diff:+.2f} | {se:.2f} | "
                f"{'yes' if abs(diff) <= 2 * se else 'NO'} |"
            )
    return lines


def summary() -> str:
    runs = load(CURVES)
    lines = [
        "# Learning on Reacher-v5",
        "",
        "`python bench/learning.py --jobs 2` (seeds 0-4; one torch thread per run, two runs at a "
        "time on 2 cores; wall time per run includes evaluation)",
        "",
        "Cells: mean +- population std over seeds of the deterministic evaluation return "
        "(10 episodes). Wall times are not a speed benchmark: the runs shared the 2 cores "
        "with each other and often with test suites (speed: bench/end_to_end_ab.py).",
        "",
        *table(runs),
    ]
    lines += ["", *verdicts(runs)]
    before = load(BEFORE)
    if before:
        lines += [
            "",
            "## sacrl before and after the fused updates (issue 8)",
            "",
            f"Before: {BEFORE.name}/, session 2's code (TorchRL losses for sac_v and td3, "
            "per-tensor parameters). Now: the fused updates. Same settings and seeds 0-2; "
            "the table above may hold more seeds. Welch standard error of the difference.",
            "",
            *before_after(runs, before),
        ]
    text = "\n".join(lines) + "\n"
    (RESULTS / "learning.md").write_text(text)
    return text


def mean_at(runs: list[dict], tool: str, algo: str, point: int) -> float | None:
    vals = [dict(map(tuple, r["curve"])).get(point) for r in runs]
    vals = [v for r, v in zip(runs, vals, strict=True) if r["tool"] == tool and r["algo"] == algo]
    vals = [v for v in vals if v is not None]
    return statistics.mean(vals) if vals else None


def verdicts(runs: list[dict]) -> list[str]:
    """Issue 3's targets, checked on the means: better than -4.5 at 50k for sac and td3,
    and no worse than Stable-Baselines3 at each point."""
    out = [
        "Targets (on the means over seeds; sacrl's rows with SB3's settings, "
        + ", ".join(f"{mine} for {algo}" for algo, mine in MATCHING.items())
        + "):"
    ]
    for algo, mine in MATCHING.items():
        ours, theirs = mean_at(runs, "sacrl", mine, 50_000), mean_at(runs, "sb3", algo, 50_000)
        if ours is None:
            continue
        out.append(
            f"- {algo} at 50k: {ours:.2f} (target > -4.50): {'met' if ours > -4.5 else 'NOT met'}"
        )
        worse = [
            p
            for p in POINTS
            if (mean_at(runs, "sacrl", mine, p) or -1e9) < (mean_at(runs, "sb3", algo, p) or -1e9)
        ]
        out.append(
            f"- {algo} no worse than SB3 at {', '.join(f'{p // 1000}k' for p in POINTS)}: "
            + (
                "met"
                if not worse and theirs is not None
                else "NOT met at " + ", ".join(f"{p // 1000}k" for p in worse)
            )
        )
        out.append(f"  - sacrl - SB3 (Welch s.e.): {gaps(runs, mine, algo)}")
        out.append(f"  - paired by seed, mean of (sacrl - SB3) (s.e.): {paired(runs, mine, algo)}")
    return out


def paired(runs: list[dict], mine: str, algo: str) -> str:
    """The mean over seeds of each seed's sacrl - SB3 difference, and its standard error:
    seeds both tools ran, compared seed by seed (a seed's env draws, the same for both
    tools, move both: seed 2 is easy for every tool)."""

    def by_seed(tool: str, label: str) -> dict[int, dict]:
        return {
            r["seed"]: dict(map(tuple, r["curve"]))
            for r in runs
            if r["tool"] == tool and r["algo"] == label
        }

    ours, theirs = by_seed("sacrl", mine), by_seed("sb3", algo)
    seeds = sorted(set(ours) & set(theirs))
    cells = []
    for point in POINTS:
        diffs = [ours[s][point] - theirs[s][point] for s in seeds
                 if point in ours[s] and point in theirs[s]]  # fmt: skip
        if len(diffs) < 2:
            continue
        se = statistics.stdev(diffs) / len(diffs) ** 0.5
        cells.append(f"{point // 1000}k {statistics.mean(diffs):+.2f} ({se:.2f})")
    return f"seeds {seeds}: " + ", ".join(cells)


def gaps(runs: list[dict], mine: str, algo: str) -> str:
    """The difference of means against SB3 at each point and its standard error, so a
    missed target can be told from noise."""
    cells = []
    for point in POINTS:
        a = values_at([r for r in runs if r["tool"] == "sacrl" and r["algo"] == mine], point)
        b = values_at([r for r in runs if r["tool"] == "sb3" and r["algo"] == algo], point)
        if len(a) < 2 or len(b) < 2:
            continue
        diff = statistics.mean(a) - statistics.mean(b)
        se = (statistics.variance(a) / len(a) + statistics.variance(b) / len(b)) ** 0.5
        cells.append(f"{point // 1000}k {diff:+.2f} ({se:.2f})")
    return ", ".join(cells)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--child", nargs=3, metavar=("TOOL", "ALGO", "SEED"))
    p.add_argument("--frames", type=int, default=FRAMES)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--summary", action="store_true")
    p.add_argument(
        "--runs",
        nargs="+",
        default=[f"{t}:{a}" for t, a in RUNS],
        help="which tool:algo pairs to run (default: all)",
    )
    args = p.parse_args()
    if args.child:
        tool, algo, seed = args.child
        return child(tool, algo, int(seed), args.frames)
    if not args.summary:
        todo = [
            (t, a, s)
            for s in args.seeds
            for t, a in RUNS
            if f"{t}:{a}" in args.runs and not (CURVES / f"{t}_{a}_{s}.json").exists()
        ]
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda job: launch(job, args.frames), todo))
    print(summary())


if __name__ == "__main__":
    main()
