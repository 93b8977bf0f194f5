"""MP4 videos of the deterministic policy, rendered offscreen on the CPU.

The video env is the run's own gymnasium env (same id and kwargs, so the same reward and
the same disabled legs) made with ``render_mode="rgb_array"``; MuJoCo renders through EGL
(``MUJOCO_GL=egl``, set here unless the user chose another backend).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.envs import plain

os.environ.setdefault("MUJOCO_GL", "egl")

WIDTH, HEIGHT = 480, 360


def make_render_env(env_cfg: Mapping[str, Any], width: int = WIDTH, height: int = HEIGHT):
    import gymnasium as gym

    import sacrl.envs  # noqa: F401  (registers the sacrl/ ids)

    kwargs = dict(plain(env_cfg.get("kwargs") or {}))
    if env_cfg.get("max_episode_steps"):
        kwargs["max_episode_steps"] = int(env_cfg["max_episode_steps"])
    return gym.make(env_cfg["id"], render_mode="rgb_array", width=width, height=height, **kwargs)


def act(policy, obs: np.ndarray) -> np.ndarray:
    td = TensorDict({"observation": torch.as_tensor(obs, dtype=torch.float32)}, [])
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        return policy(td)["action"].numpy()


def record_episode(env, policy, seed: int) -> tuple[list[np.ndarray], float]:
    """One episode's frames (the reset state first) and its return."""
    obs, _ = env.reset(seed=int(seed))
    frames, total, done = [env.render()], 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(act(policy, obs))
        frames.append(env.render())
        total += float(reward)
        done = terminated or truncated
    return frames, total


def write_mp4(frames: list[np.ndarray], path: str | Path, fps: int) -> Path:
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # macro_block_size=1: keep the exact frame size (no silent resize to a multiple of 16)
    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=1) as writer:
        for frame in frames:
            writer.append_data(np.asarray(frame, dtype=np.uint8))
    return path


def fps_of(env) -> int:
    return int(round(env.metadata.get("render_fps") or 30))


def record(
    env_cfg, policy, seed: int, path: str | Path, width: int = WIDTH, height: int = HEIGHT
) -> tuple[Path, float, int]:
    """Render one deterministic episode to ``path``: (path, return, frame count)."""
    env = make_render_env(env_cfg, width, height)
    try:
        frames, total = record_episode(env, policy, seed)
        return write_mp4(frames, path, fps_of(env)), total, len(frames)
    finally:
        env.close()
