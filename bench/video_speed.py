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
    start = time.perf_counter()
    env = ant()
    env.render()
    for _ in range(frames - 1):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
        env.render()
    env.close()
    return frames, time.perf_counter() - start


def ant(seed: int = 7):
    import gymnasium as gym

    env = gym.make("Ant-v5", render_mode="rgb_array", width=SIZE[0], height=SIZE[1])
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return env


def stages(frames: int = 10, passes: int = 3) -> dict[str, float]:
    """Milliseconds a frame of Ant spends in each stage, gymnasium's default viewer beside
    sacrl's (``sacrl.video.frame_reader``), interleaved ``passes`` times: medians."""
    import mujoco
    import numpy as np

    from sacrl.video import frame_reader

    gym_env, sacrl_env = ant(), ant()
    gym_env.render()
    sacrl_read = frame_reader(sacrl_env)
    g, s = gym_env.unwrapped.mujoco_renderer.viewer, sacrl_env.unwrapped.mujoco_renderer.viewer
    rgb = np.empty(3 * SIZE[0] * SIZE[1], np.uint8)
    depth = np.empty(SIZE[0] * SIZE[1], np.float32)

    def draw(v, flag=None):
        v.make_context_current()
        if flag is not None:
            v.scn.flags[flag] = 0
        mujoco.mjr_render(v.viewport, v.scn, v.con)
        if flag is not None:
            v.scn.flags[flag] = 1

    def read(v, depth=None):
        v.make_context_current()
        mujoco.mjr_readPixels(rgb, depth, v.viewport, v.con)

    flags = mujoco.mjtRndFlag
    work = {
        "gymnasium env.render()": lambda: (g.make_context_current(), gym_env.render()),
        "sacrl frame": sacrl_read,
        "env.step": lambda: gym_env.step(gym_env.action_space.sample()),
        "mjr_render (shadow map 4096)": lambda: draw(g),
        "mjr_render, shadow map 2048": lambda: draw(s),
        "mjr_render, no shadows": lambda: draw(g, flags.mjRND_SHADOW),
        "mjr_render, no reflection": lambda: draw(g, flags.mjRND_REFLECTION),
        "mjr_readPixels rgb": lambda: read(g),
        "mjr_readPixels rgb+depth": lambda: read(g, depth),
    }
    ms = {k: [] for k in work}
    for _ in range(passes):
        for key, fn in work.items():
            start = time.perf_counter()
            for _ in range(frames):
                fn()
            ms[key].append((time.perf_counter() - start) / frames * 1e3)
    gym_env.close()
    sacrl_env.close()
    return {k: statistics.median(v) for k, v in ms.items()}


def picture(frames: int = 30) -> dict[str, float]:
    """sacrl's Ant frames against gymnasium's ``render()`` at the same states (seeded random
    actions): the share of pixels that differ and the PSNR, beside the PSNR of the MP4's
    decoded frames against the frames sent to it (H.264's own loss)."""
    import imageio.v3 as iio
    import numpy as np

    from sacrl.video import Mp4, frame_reader

    def run(read_of) -> np.ndarray:
        env = ant()
        read = read_of(env)
        out = [read().copy()]  # the viewer made here, its camera aimed at the reset's pose
        for _ in range(frames - 1):
            env.step(env.action_space.sample())
            out.append(read().copy())
        env.close()
        return np.stack(out)

    theirs, ours = run(lambda env: env.render), run(frame_reader)
    path = Path(tempfile.mkdtemp()) / "picture.mp4"
    with Mp4(path, 20) as mp4:
        for frame in ours:
            mp4.write(frame)
    decoded = iio.imread(path)

    def psnr(a, b) -> float:
        mse = np.mean((a.astype(np.float64) - b) ** 2)
        return float("inf") if mse == 0 else float(10 * np.log10(255**2 / mse))

    differ = np.abs(ours.astype(np.int16) - theirs).max(-1)
    return {
        "frames": frames,
        "pixels_differing": float((differ > 0).mean()),
        "pixels_differing_by_more_than_8": float((differ > 8).mean()),
        "psnr_db_vs_gymnasium": psnr(ours, theirs),
        "psnr_db_h264": psnr(decoded, ours),
    }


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
    meta["stage_ms"], meta["picture"] = stages(), picture()
    meta["loadavg_end"] = open("/proc/loadavg").read()
    meta["minutes"] = (time.time() - started) / 60
    write_results(args.name, meta, rows, body(meta, rows, args))


def body(meta: dict, rows: list[dict], args) -> list[str]:
    fps = {w: [r["fps"] for r in rows if r["way"] == w] for w in ("sacrl", "gymnasium")}
    med = {w: statistics.median(v) for w, v in fps.items()}
    ratios = [s / g for s, g in zip(fps["sacrl"], fps["gymnasium"], strict=True)]
    h, p = meta["host"], meta["picture"]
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
        "Where a frame's time goes, after the rounds (ms a frame; gymnasium's default viewer "
        "and sacrl's, one Ant env each, 10 frames a stage, the stages interleaved 3 times, "
        "medians):",
        "",
        "| stage | ms |",
        "|---|---|",
        *(f"| {k} | {v:.1f} |" for k, v in meta["stage_ms"].items()),
        "",
        f"The picture ({p['frames']} frames at the same states, seeded random actions): "
        f"{p['pixels_differing']:.3%} of sacrl's pixels differ from gymnasium's `render()` "
        f"({p['pixels_differing_by_more_than_8']:.3%} by more than 8 of 255), PSNR "
        f"{p['psnr_db_vs_gymnasium']:.1f} dB against it; the MP4's decoded frames are "
        f"{p['psnr_db_h264']:.1f} dB from the frames sent to it (H.264's own loss).",
    ]
    return lines


if __name__ == "__main__":
    main()
