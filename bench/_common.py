"""What the bench scripts share: a result written as bench/results/<name>.json and .md, the
host and commit it was measured on, and the sacrl and Stable-Baselines3 runs of the same
settings that the A/B against SB3 compares."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def write_results(name: str, meta: dict, rows: list, body: list[str]) -> None:
    """``<name>.json`` (``meta`` and ``rows``) and ``<name>.md``: a title, the command
    (``meta["command"]``), then ``body``; the markdown is printed too."""
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    lines = [f"# {name}", "", f"`{meta['command']}`", "", *body]
    (RESULTS / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def host() -> dict:
    """The CPU's model name, its cores and the load average when the measurement began."""
    cpu = next(
        (line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if "model name" in line),
        platform.processor(),
    )
    return {"cpu": cpu, "cores": os.cpu_count(), "loadavg_start": open("/proc/loadavg").read()}


def commit() -> str:
    """The checkout's commit, marked when src/, bench/ or conf/ differ from it."""
    root = Path(__file__).resolve().parents[1]  # the paths below are the repository's
    sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "src", "bench", "conf"], cwd=root,
                           capture_output=True, text=True)  # fmt: skip
    return sha.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def sacrl_overrides(algo: str, env: str, warmup: int, total: int, threads: int, extra=()):
    """A measured run's overrides: the algo's default networks, batch 256, one update a frame,
    ``warmup`` random frames, evaluation and checkpoints off; ``extra`` comes last, so it wins
    a key they share."""
    return [
        f"algo={algo}", f"env={env}", f"runtime.threads={threads}", "progress=false",
        f"offpolicy.init_random_frames={warmup}", f"total_frames={total}",
        "offpolicy.batch_size=256", "offpolicy.utd_ratio=1", "eval.every=0", "ckpt_every=0",
        f"offpolicy.log_every={warmup}", *extra,
    ]  # fmt: skip


def sacrl_config(overrides: list[str]):
    from hydra import compose, initialize_config_dir

    import sacrl.envs  # noqa: F401  (registers the sacrl/ ids)
    from sacrl.app import config_dir

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose("config", overrides=overrides)


def sb3_model(algo: str, env: str, warmup: int, threads: int):
    """SB3's SAC or TD3 with the settings of sacrl's run of the same algo and env: the
    gymnasium id its env config names (``sacrl/AntLegs-v0`` is Ant-v5 with a leaner step,
    tested bit for bit), its hidden sizes, lr, gamma, tau (TD3: its exploration noise, target
    smoothing and policy delay), batch 256, one update per frame, ``warmup`` random frames."""
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3 import SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(threads)
    cfg = sacrl_config(sacrl_overrides(algo, env, warmup, warmup, threads))
    a = cfg.algo
    gym_env = gym.make(cfg.env.id)
    kwargs = {"learning_rate": a.lr, "gamma": a.gamma, "tau": a.tau}
    if algo == "td3":  # SB3's TD3 explores only with an action_noise; sacrl's noise scales
        half = (gym_env.action_space.high - gym_env.action_space.low) / 2  # with the half range
        kwargs.update(
            action_noise=NormalActionNoise(np.zeros_like(half), a.exploration_noise * half),
            policy_delay=a.policy_delay,
            target_policy_noise=a.policy_noise,
            target_noise_clip=a.noise_clip,
        )
    cls = TD3 if algo == "td3" else SAC  # SB3 has no SAC-V: its SAC is the reference
    return cls("MlpPolicy", gym_env, batch_size=cfg.offpolicy.batch_size,
               learning_starts=warmup, train_freq=1, gradient_steps=1,
               buffer_size=cfg.offpolicy.buffer_size,
               policy_kwargs={"net_arch": list(a.hidden_sizes)}, device="cpu", seed=0,
               **kwargs)  # fmt: skip
