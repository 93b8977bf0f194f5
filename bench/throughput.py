"""End-to-end training throughput: sacrl against Stable-Baselines3, same settings.

Batch 256, 256-256 networks, one gradient update per env frame, the same random warm-up,
the same torch thread count; evaluation off. Both tools step the same gymnasium env: the one
sacrl's env config names (``sacrl/Reacher-v0`` for Reacher-v5 and ``sacrl/AntLegs-v0``
for Ant-v5: their dynamics and reward with a leaner step, tested bit for bit), and SB3 gets
the hidden sizes, lr, gamma and tau of sacrl's config (TD3: its exploration noise, which SB3's
TD3 has none of by default, target smoothing and policy delay). Each
measurement is a fresh subprocess, the tools alternate, and the table quotes medians of env
frames per second over the learning phase (warm-up excluded) and their ratio.

    python bench/throughput.py --envs Reacher-v5 Ant-v5 --algos sac --repeats 3
    python bench/throughput.py --algos sac sac_v td3   # sac_v against SB3's SAC (no SAC-V there)
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import write_results  # bench/, the script's own folder

SACRL_ENV = {"Reacher-v5": "reacher", "Ant-v5": "ant"}


def sacrl_overrides(
    algo: str, env_id: str, warmup: int, frames: int, threads: int, extra=()
) -> list[str]:
    """The sacrl overrides of a measurement; ``extra`` comes last, so it wins a key they share."""
    return [
        f"algo={algo}",
        f"env={SACRL_ENV[env_id]}",
        f"threads={threads}",
        "progress=false",
        f"offpolicy.init_random_frames={warmup}",
        f"total_frames={warmup + frames}",
        "offpolicy.batch_size=256",
        "algo.hidden_sizes=[256,256]",
        "offpolicy.utd_ratio=1",
        "eval_every=0",
        "ckpt_every=0",
        f"log_every={warmup}",
        *extra,
    ]


def sacrl_config(overrides: list[str]):
    from hydra import compose, initialize_config_dir

    import sacrl.envs  # noqa: F401  (registers the sacrl/ ids)
    from sacrl.app import config_dir

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose("config", overrides=overrides)


def sb3_model(algo: str, env_id: str, warmup: int, frames: int, threads: int, extra=()):
    """SB3's SAC or TD3 with the settings sacrl's run of the same overrides has: the gymnasium
    id its env config names, its hidden sizes, lr, gamma, tau (TD3: its exploration noise,
    target smoothing and policy delay), batch 256, one update per frame, ``warmup`` random
    frames first."""
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(threads)
    cfg = sacrl_config(sacrl_overrides(algo, env_id, warmup, frames, threads, extra))
    a = cfg.algo
    env = gym.make(cfg.env.id)
    kwargs = {"learning_rate": a.lr, "gamma": a.gamma, "tau": a.tau}
    if algo == "td3":  # SB3's TD3 explores only with an action_noise; sacrl's noise scales
        half = (env.action_space.high - env.action_space.low) / 2  # with the half range
        kwargs.update(
            action_noise=NormalActionNoise(np.zeros_like(half), a.exploration_noise * half),
            policy_delay=a.policy_delay,
            target_policy_noise=a.policy_noise,
            target_noise_clip=a.noise_clip,
        )
    cls = TD3 if algo == "td3" else SAC  # SB3 has no SAC-V: its SAC is the reference
    return cls(
        "MlpPolicy",
        env,
        batch_size=cfg.offpolicy.batch_size,
        learning_starts=warmup,
        train_freq=1,
        gradient_steps=1,
        buffer_size=cfg.offpolicy.buffer_size,
        policy_kwargs={"net_arch": list(a.hidden_sizes)},
        device="cpu",
        seed=0,
        **kwargs,
    )


def run_sb3(algo: str, env_id: str, warmup: int, frames: int, threads: int, extra=()) -> float:
    """``sb3_model``'s frames/s over the ``frames`` learning frames after its warm-up."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Clock(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == warmup:
                self.t0 = time.perf_counter()
            return True

    model = sb3_model(algo, env_id, warmup, frames, threads, extra)
    clock = Clock()
    model.learn(total_timesteps=warmup + frames, callback=clock)
    return frames / (time.perf_counter() - clock.t0)


def learning_phase(rows: list[dict], warmup: int) -> dict:
    """Frames per second between the first metrics row at or past the warm-up and the last
    row, and the frame counts of the evaluations timed inside that window (a row's ``wall_s``
    is taken before its own evaluation, so the last row's is outside)."""
    window = [r for r in rows if int(r["frames"]) >= warmup]
    if len(window) < 2:
        raise ValueError(
            "no two metrics rows from the warm-up on: warm-up and budget multiples of log_every"
        )
    first, last = window[0], window[-1]
    fps = (int(last["frames"]) - int(first["frames"])) / (
        float(last["wall_s"]) - float(first["wall_s"])
    )
    evals = [r for r in window[:-1] if r.get("eval/return_mean")]
    return {
        "fps": fps,
        "eval_frames": [int(r["frames"]) for r in evals],
        "eval_length_mean": [float(r["eval/length_mean"]) for r in evals],
    }


def run_sacrl(
    algo: str, env_id: str, warmup: int, frames: int, threads: int, extra: list[str]
) -> dict:
    """A sacrl run in a temporary folder; its ``learning_phase``."""
    import csv

    from sacrl.run import train

    cfg = sacrl_config(sacrl_overrides(algo, env_id, warmup, frames, threads, extra))
    with tempfile.TemporaryDirectory() as run_dir:
        train(cfg, run_dir)
        with open(Path(run_dir) / "metrics.csv") as f:
            rows = list(csv.DictReader(f))
    return learning_phase(rows, warmup)


def one(args) -> None:
    """Child process: one measurement, printed as JSON."""
    if args.tool == "sb3":
        res = {
            "fps": run_sb3(args.algo, args.env, args.warmup, args.frames, args.threads, args.extra)
        }
    else:
        res = run_sacrl(args.algo, args.env, args.warmup, args.frames, args.threads, args.extra)
    print(json.dumps(res))


def measure_one(tool: str, algo: str, env: str, args) -> dict:
    """One measurement in a fresh process: ``fps`` (sacrl: also its ``learning_phase``)."""
    cmd = [sys.executable, __file__, "--one", tool, "--algos", algo, "--envs", env]
    cmd += ["--warmup", str(args.warmup), "--frames", str(args.frames)]
    cmd += ["--threads", str(args.threads), "--", *args.extra]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(tool: str, algo: str, env: str, args) -> float:
    return measure_one(tool, algo, env, args)["fps"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["Reacher-v5", "Ant-v5"])
    p.add_argument("--algos", nargs="+", default=["sac"])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--warmup", type=int, default=1000)
    p.add_argument("--frames", type=int, default=3000)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--one", choices=["sb3", "sacrl"])
    p.add_argument("--name", default="throughput")
    p.add_argument("extra", nargs="*", help="extra sacrl overrides, after --")
    args = p.parse_args()
    if args.one:
        args.tool, args.algo, args.env = args.one, args.algos[0], args.envs[0]
        return one(args)
    table = []
    for env in args.envs:
        for algo in args.algos:
            fps = {"sacrl": [], "sb3": []}
            for r in range(args.repeats):
                for tool in ("sacrl", "sb3") if r % 2 == 0 else ("sb3", "sacrl"):
                    fps[tool].append(measure(tool, algo, env, args))
                    print(f"{env} {algo} {tool}: {fps[tool][-1]:.1f} frames/s", flush=True)
            med = {k: statistics.median(v) for k, v in fps.items()}
            table.append(
                {
                    "env": env,
                    "algo": algo,
                    "sacrl_fps": fps["sacrl"],
                    "sb3_fps": fps["sb3"],
                    "sacrl_median": med["sacrl"],
                    "sb3_median": med["sb3"],
                    "ratio": med["sacrl"] / med["sb3"],
                }
            )
    write(table, args)


def write(table: list[dict], args) -> None:
    command = "python bench/throughput.py " + " ".join(sys.argv[1:])
    meta = {
        "command": command,
        "threads": args.threads,
        "warmup": args.warmup,
        "frames": args.frames,
        "repeats": args.repeats,
        "date": time.strftime("%Y-%m-%d"),
    }
    lines = [
        f"{args.repeats} alternating runs each, {args.frames} learning frames after "
        f"{args.warmup} random ones, torch threads {args.threads}, medians.",
        "",
        "| env | algo | sacrl frames/s | SB3 frames/s | ratio |",
        "|---|---|---|---|---|",
    ]
    for row in table:
        lines.append(
            f"| {row['env']} | {row['algo']} | {row['sacrl_median']:.1f} | "
            f"{row['sb3_median']:.1f} | {row['ratio']:.2f}x |"
        )
    write_results(args.name, meta, table, lines)


if __name__ == "__main__":
    main()
