"""MP4 videos of the deterministic policy, rendered offscreen on the CPU.

A video is an episode of the run's own TorchRL env built with ``render_size`` (the same
gymnasium id and kwargs, so the same reward and the same disabled legs), a frame after the
reset and after every step, each sent to the encoder (ffmpeg, its own process) as soon as it
is drawn: no episode of frames held in memory.

A MuJoCo env's frame is drawn by gymnasium's own offscreen viewer (its scene, camera and
options, so ``render()`` gives the same pixels, tested) without the depth buffer ``render()``
reads too and throws away, and with the light's shadow map at ``SHADOW_SIZE`` squared
instead of MuJoCo's default 4096: without a GPU, EGL renders on the CPU, where drawing
that map is a large share of a frame. The picture differs from gymnasium's default only
on shadow edges, by less than the video codec loses; bench/video_speed.py measures both
(its record: bench/results/video_speed_epyc.md). Other envs (Drake) give ``render()``'s
frames. ``MUJOCO_GL=egl`` is set here unless the user chose another backend.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

os.environ.setdefault("MUJOCO_GL", "egl")

WIDTH, HEIGHT = 480, 360
MAX_STEPS = 100_000  # a safety net: episodes end through the env's own time limit
SHADOW_SIZE = 2048  # pixels a side of the shadow map (a model asking for less keeps its own)


def frame_reader(raw) -> Callable[[], np.ndarray]:
    """A function returning the gymnasium env ``raw``'s current frame as ``render()`` would
    (height x width x 3 uint8; a view, valid until the next call). For a MuJoCo env made
    with ``render_mode="rgb_array"``, called before its first ``render()``, it also sets the
    shadow map's size for that env's viewer (and its ``render()``)."""
    renderer = getattr(raw.unwrapped, "mujoco_renderer", None)
    if renderer is None or raw.render_mode != "rgb_array":
        return raw.render
    import mujoco

    quality = raw.unwrapped.model.vis.quality  # read when the viewer's GL context is made
    quality.shadowsize = min(quality.shadowsize, SHADOW_SIZE)
    viewer = offscreen_viewer(renderer)
    if renderer.camera_id is not None:  # as OffScreenViewer.render sets it for every frame
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        if renderer.camera_id == -1:
            viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        viewer.cam.fixedcamid = renderer.camera_id
    rect = viewer.viewport
    rgb = np.empty(3 * rect.width * rect.height, dtype=np.uint8)
    image = rgb.reshape(rect.height, rect.width, 3)[::-1]  # OpenGL's rows are bottom-up
    model, data, everything = raw.unwrapped.model, raw.unwrapped.data, mujoco.mjtCatBit.mjCAT_ALL

    def read() -> np.ndarray:
        viewer.make_context_current()  # another env's viewer may have made its own current
        mujoco.mjv_updateScene(
            model, data, viewer.vopt, viewer.pert, viewer.cam, everything, viewer.scn
        )
        mujoco.mjr_render(rect, viewer.scn, viewer.con)
        mujoco.mjr_readPixels(rgb, None, rect, viewer.con)
        return image

    return read


def offscreen_viewer(renderer):
    """gymnasium's ``MujocoRenderer``'s rgb_array viewer, made on first use as ``render()``
    makes it: the one place that calls its private ``_get_viewer``."""
    return renderer._get_viewer(render_mode="rgb_array")


def record_rollout(
    env, policy, seed: int, path: str | Path, progress: bool | None = False
) -> tuple[Path, float, int]:
    """One deterministic episode of ``env`` (made with ``render_size``) from ``seed``, written
    to ``path``: (path, return, frame count = steps + 1).

    ``progress``: a bar of the frames on stderr and a summary line at the end (True), the
    same on a terminal only (None), nothing (False, what training's videos use).
    """
    from sacrl.envs import gym_env  # after MUJOCO_GL is set above

    raw = gym_env(env)
    if raw.render_mode != "rgb_array":
        raise ValueError("record_rollout needs an env made with make_env(..., render_size=...)")
    fps = int(round(raw.metadata.get("render_fps") or 30))
    limit = getattr(raw.spec, "max_episode_steps", None)
    path = Path(path)
    start = time.perf_counter()
    env.set_seed(int(seed))
    td = env.reset()
    frame = frame_reader(raw)
    with Mp4(path, fps) as mp4, _bar(path, limit and limit + 1, progress) as bar:
        shown = not bar.disable  # asked for, or on a terminal (closing sets it)

        def add(*_) -> None:
            mp4.write(frame())
            bar.update()

        add()
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            out = env.rollout(
                MAX_STEPS,
                policy,
                tensordict=td,
                auto_reset=False,
                break_when_any_done=True,
                callback=add,
            )
        add()  # the rollout calls back after every step but the last
    seconds = time.perf_counter() - start
    if shown:
        print(summary(path, mp4.frames, seconds), file=sys.stderr)
    return path, float(out["next", "episode_reward"][-1].sum()), mp4.frames


def summary(path: Path, frames: int, seconds: float) -> str:
    return (
        f"sacrl.video: {path}: {frames} frames in {seconds:.1f} s "
        f"({frames / max(seconds, 1e-9):.1f} frames/s)"
    )


def _bar(path: Path, total: int | None, progress: bool | None):
    from tqdm import tqdm

    disable = None if progress is None else not progress  # None: on a terminal only
    return tqdm(total=total, desc=path.name, unit="frame", disable=disable, dynamic_ncols=True)


class Mp4:
    """An H.264 MP4 written a frame at a time through imageio's ffmpeg pipe."""

    def __init__(self, path: str | Path, fps: int):
        import imageio.v2 as imageio

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # macro_block_size=1: keep the exact frame size (no silent resize to a multiple of 16)
        self.writer = imageio.get_writer(self.path, fps=fps, codec="libx264", macro_block_size=1)
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        self.writer.append_data(np.asarray(frame, dtype=np.uint8))
        self.frames += 1

    def __enter__(self) -> Mp4:
        return self

    def __exit__(self, *_) -> None:
        self.writer.close()


def record(
    env_cfg: Mapping[str, Any],
    policy,
    seed: int,
    path: str | Path,
    width: int = WIDTH,
    height: int = HEIGHT,
    progress: bool | None = False,
) -> tuple[Path, float, int]:
    """Build a rendering env from ``env_cfg`` and record one episode: (path, return, frames)."""
    from sacrl.envs import make_env

    env = make_env(env_cfg, seed=seed, render_size=(width, height))
    try:
        return record_rollout(env, policy, seed, path, progress)
    finally:
        env.close()
