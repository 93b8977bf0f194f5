"""MP4 videos of the deterministic policy, rendered offscreen on the CPU.

A video is an episode of the run's own TorchRL env built with ``render_size`` (the same
gymnasium id and kwargs, so the same reward and the same disabled legs), its frames taken
from the gymnasium env's ``render()`` after the reset and after every step. MuJoCo renders
through EGL (``MUJOCO_GL=egl``, set here unless the user chose another backend); the Drake
env renders without MuJoCo (see its module).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

os.environ.setdefault("MUJOCO_GL", "egl")

WIDTH, HEIGHT = 480, 360
MAX_STEPS = 100_000  # a safety net: episodes end through the env's own time limit


def record_rollout(env, policy, seed: int, path: str | Path) -> tuple[Path, float, int]:
    """One deterministic episode of ``env`` (made with ``render_size``) from ``seed``, written
    to ``path``: (path, return, frame count = steps + 1)."""
    from sacrl.envs import gym_env  # after MUJOCO_GL is set above

    raw = gym_env(env)
    if raw.render_mode != "rgb_array":
        raise ValueError("record_rollout needs an env made with make_env(..., render_size=...)")
    env.set_seed(int(seed))
    td = env.reset()
    frames = [raw.render()]
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        out = env.rollout(
            MAX_STEPS,
            policy,
            tensordict=td,
            auto_reset=False,
            break_when_any_done=True,
            callback=lambda *_: frames.append(raw.render()),
        )
    frames.append(raw.render())  # the rollout calls back after every step but the last
    total = float(out["next", "episode_reward"][-1].sum())
    fps = int(round(raw.metadata.get("render_fps") or 30))
    return write_mp4(frames, path, fps), total, len(frames)


def write_mp4(frames: list[np.ndarray], path: str | Path, fps: int) -> Path:
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # macro_block_size=1: keep the exact frame size (no silent resize to a multiple of 16)
    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=1) as writer:
        for frame in frames:
            writer.append_data(np.asarray(frame, dtype=np.uint8))
    return path


def record(
    env_cfg: Mapping[str, Any],
    policy,
    seed: int,
    path: str | Path,
    width: int = WIDTH,
    height: int = HEIGHT,
) -> tuple[Path, float, int]:
    """Build a rendering env from ``env_cfg`` and record one episode: (path, return, frames)."""
    from sacrl.envs import make_env

    env = make_env(env_cfg, seed=seed, render_size=(width, height))
    try:
        return record_rollout(env, policy, seed, path)
    finally:
        env.close()
