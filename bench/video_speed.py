"""Video frames/s on Ant at 640x480: sacrl's path against gymnasium's own rendering, in one
process, alternated.

sacrl's path is ``sacrl.video.record``, what ``python -m sacrl.evaluate <run> video=true
width=640 height=480`` runs for each video: the run's env (``env=ant``, sacrl/AntLegs-v0,
Ant-v5's model) made with ``render_size``, the deterministic policy (SAC's default networks
at their initial weights, seed 0), a frame after the reset and every step, the MP4 encoded.
gymnasium's is ``gym.make("Ant-v5", render_mode="rgb_array", width=640, height=480)``,
``env.step`` with sampled actions and ``env.render()`` per step, its frames thrown away (no
encoding). Each side builds its env, renders ``--frames`` frames and closes it inside its
timing; frames/s = frames / seconds. A last pass times the stages of one frame.

    python bench/video_speed.py --frames 300 --rounds 5 --name video_speed_epyc
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path

from _common import commit, host, sacrl_config, write_results  # bench/, the script's folder

os.environ.setdefault("MUJOCO_GL", "egl")  # as sacrl.video sets it, before any GL import
SIZE = (640, 480)


def arguments() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--name", default="video_speed")
    p.add_argument("--note", default="", help="what else ran on the host")
    return p.parse_args()


def sacrl_side(frames: int):
    """A function rendering ``frames`` frames the way sacrl.evaluate does: (frames, seconds)."""
    import torch
    from hydra.utils import instantiate

    from sacrl import video
    from sacrl.algos import SeedView
    from sacrl.envs import make_env

    cfg = sacrl_config(["algo=sac", "env=ant", f"env.max_episode_steps={frames - 1}"])
    torch.manual_seed(0)
    probe = make_env(cfg.env, seed=0)
    agent = instantiate(cfg.algo, _convert_="all")(probe, device="cpu")
    probe.close()
    policy = SeedView(agent, 0).policy
    out = Path(tempfile.mkdtemp()) / "episode_0.mp4"

    def run() -> tuple[int, float]:
        start = time.perf_counter()
        _, _, n = video.record(cfg.env, policy, 7, out, *SIZE)
        return n, time.perf_counter() - start

    return run


def gymnasium_side(frames: int) -> tuple[int, float]:
    import gymnasium as gym

    start = time.perf_counter()
    env = gym.make("Ant-v5", render_mode="rgb_array", width=SIZE[0], height=SIZE[1])
    env.reset(seed=7)
    env.action_space.seed(7)
    env.render()
    for _ in range(frames - 1):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
        env.render()
    env.close()
    return frames, time.perf_counter() - start


def stages(repeats: int = 20) -> dict[str, float]:
    """Milliseconds a frame of Ant at 640x480 spends in each stage (gymnasium's viewer)."""
    import gymnasium as gym
    import mujoco
    import numpy as np

    env = gym.make("Ant-v5", render_mode="rgb_array", width=SIZE[0], height=SIZE[1])
    env.reset(seed=7)
    env.render()
    v = env.unwrapped.mujoco_renderer.viewer
    rgb = np.empty(3 * SIZE[0] * SIZE[1], np.uint8)
    depth = np.empty(SIZE[0] * SIZE[1], np.float32)
    read = mujoco.mjr_readPixels
    flags = mujoco.mjtRndFlag

    def ms(fn) -> float:
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        return (time.perf_counter() - start) / repeats * 1e3

    def draw_without(flag=None):
        if flag is not None:
            v.scn.flags[flag] = 0
        mujoco.mjr_render(v.viewport, v.scn, v.con)
        if flag is not None:
            v.scn.flags[flag] = 1

    out = {
        "env.render()": ms(env.render),
        "env.step": ms(lambda: env.step(env.action_space.sample())),
        "mjr_render": ms(draw_without),
        "mjr_render, no shadows": ms(lambda: draw_without(flags.mjRND_SHADOW)),
        "mjr_render, no reflection": ms(lambda: draw_without(flags.mjRND_REFLECTION)),
        "mjr_readPixels rgb": ms(lambda: read(rgb, None, v.viewport, v.con)),
        "mjr_readPixels rgb+depth": ms(lambda: read(rgb, depth, v.viewport, v.con)),
    }  # fmt: skip
    env.close()
    return out


def main() -> None:
    import torch

    args = arguments()
    torch.set_num_threads(1)
    sacrl_run, started = sacrl_side(args.frames), time.time()
    meta = {"command": "python " + shlex.join(sys.argv), "host": host(), "commit": commit(),
            "frames": args.frames, "size": SIZE, "note": args.note}  # fmt: skip
    rows = []
    for i in range(args.rounds):
        order = ("sacrl", "gymnasium") if i % 2 == 0 else ("gymnasium", "sacrl")
        for way in order:
            n, s = sacrl_run() if way == "sacrl" else gymnasium_side(args.frames)
            rows.append({"round": i, "way": way, "frames": n, "seconds": s, "fps": n / s,
                         "loadavg": open("/proc/loadavg").read().split()[:3]})  # fmt: skip
            print(rows[-1], flush=True)
    meta["stage_ms"] = stages()
    meta["loadavg_end"] = open("/proc/loadavg").read()
    meta["minutes"] = (time.time() - started) / 60
    write_results(args.name, meta, rows, body(meta, rows, args))


def body(meta: dict, rows: list[dict], args) -> list[str]:
    fps = {w: [r["fps"] for r in rows if r["way"] == w] for w in ("sacrl", "gymnasium")}
    med = {w: statistics.median(v) for w, v in fps.items()}
    ratios = [s / g for s, g in zip(fps["sacrl"], fps["gymnasium"], strict=True)]
    h = meta["host"]
    lines = [
        f"Host: {h['cpu']}, {h['cores']} cores; commit {meta['commit']}; "
        f"{time.strftime('%Y-%m-%d %H:%M')}, {meta['minutes']:.1f} min. Load average (1, 5, "
        f"15 min) {h['loadavg_start'].split()[:3]} at the start, "
        f"{meta['loadavg_end'].split()[:3]} at the end. {args.note}".strip(),
        "",
        f"{args.frames} frames of Ant at {SIZE[0]}x{SIZE[1]} a side, {args.rounds} rounds, "
        "the order alternated. sacrl: `sacrl.video.record` (env, policy, frames, MP4); "
        "gymnasium: `gym.make` + `env.step` + `env.render()` (no encoding). Medians; ratio = "
        "the median of the rounds' sacrl / gymnasium.",
        "",
        "| path | frames/s (median) | rounds |",
        "|---|---|---|",
        *(f"| {w} | {med[w]:.2f} | {', '.join(f'{x:.2f}' for x in v)} |" for w, v in fps.items()),
        "",
        f"sacrl / gymnasium: **{statistics.median(ratios):.2f}** (rounds: "
        f"{', '.join(f'{x:.2f}' for x in ratios)}).",
        "",
        "Where a frame's time goes (gymnasium's viewer, ms a frame, 20 frames each, after the "
        "rounds):",
        "",
        "| stage | ms |",
        "|---|---|",
        *(f"| {k} | {v:.1f} |" for k, v in meta["stage_ms"].items()),
    ]
    return lines


if __name__ == "__main__":
    main()
