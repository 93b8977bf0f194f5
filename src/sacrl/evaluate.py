"""``python -m sacrl.evaluate <run_dir> [key=value ...]``: a trained policy, looked at.

Loads a run's last (or best) checkpoint, evaluates the deterministic policy the way the
training loop does (same env, same evaluation seed unless ``seed=`` is given, so the
numbers match the run's own evaluation at that checkpoint) and writes a JSON summary and,
with ``video=true``, MP4 videos rendered offscreen (a bar of the frames and a summary line on
stderr on a terminal, or with ``progress=true``).

    python -m sacrl.evaluate outputs/2026-12-13/15-00-00 episodes=20 video=true
    keys: episodes (10), ckpt (last|best), seed (the run's eval seed), video (false),
          video_episodes (1), width (480), height (360), out (<run_dir>/eval/<ckpt>),
          progress (auto: on a terminal; true|false)
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig

from sacrl import checkpoint as ckpt
from sacrl.algos import SeedView
from sacrl.envs import make_env, plain
from sacrl.errors import ConfigError
from sacrl.evaluation import evaluate
from sacrl.resuming import read_config
from sacrl.rundir import EVAL_SEED_OFFSET, fit_state
from sacrl.schedules import disable_at, start_config, switch_due

DEFAULTS = {
    "episodes": 10,
    "ckpt": "last",
    "seed": None,
    "video": False,
    "video_episodes": 1,
    "width": 480,
    "height": 360,
    "out": None,
    "progress": None,
}


def parse_args(argv: list[str]) -> tuple[Path, dict]:
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        raise SystemExit(0)
    # a grid job's folder holds "=" in its name (algo=td3,seed=1): a folder is the run
    if not argv or ("=" in argv[0] and not Path(argv[0]).is_dir()):
        raise ConfigError("usage: python -m sacrl.evaluate <run_dir> [key=value ...]")
    options = dict(DEFAULTS)
    for item in argv[1:]:
        key, sep, value = item.partition("=")
        if not sep or key not in DEFAULTS:
            raise ConfigError(
                f"{item!r} is invalid: expected key=value with key one of {', '.join(DEFAULTS)}"
            )
        options[key] = _value(key, value)
    if options["ckpt"] not in ("last", "best"):
        raise ConfigError(f"ckpt={options['ckpt']} is invalid: choose last or best")
    if options["episodes"] < 1:
        raise ConfigError(f"episodes={options['episodes']} is invalid: must be >= 1")
    return Path(argv[0]), options


def _value(key: str, text: str):
    if key in ("video", "progress"):
        word = text.lower()
        if key == "progress" and word == "auto":
            return None  # on a terminal only
        if word not in ("true", "false", "1", "0", "yes", "no"):
            also = " (or auto)" if key == "progress" else ""
            raise ConfigError(f"{key}={text} is invalid: true or false{also}")
        return word in ("true", "1", "yes")
    if key in ("episodes", "video_episodes", "width", "height", "seed"):
        try:
            return int(text)
        except ValueError:
            raise ConfigError(f"{key}={text} is invalid: an integer") from None
    return text


def env_at(env_cfg, counters: dict) -> dict:
    """The env as it was at a checkpoint: legs disabled once a scheduled switch had come."""
    at = disable_at(env_cfg)
    come = at == (None, None) or switch_due(
        at, counters.get("frames", 0), counters.get("episodes", 0)
    )
    return dict(plain(env_cfg)) if come else start_config(env_cfg)


def load_policy(run_dir: Path, which: str = "last"):
    """(config, env config at the checkpoint, algo with the checkpoint's state, counters)."""
    if not (run_dir / "config.yaml").exists():
        raise ConfigError(f"{run_dir} is not a sacrl run folder: no config.yaml there")
    cfg: DictConfig = read_config(run_dir / "config.yaml")
    cfg.algo.pop("precision", None)  # a bf16 run of before its removal acted in fp32 too
    try:
        state = ckpt.load(ckpt.find_checkpoint(run_dir, f"{which}.pt"))
    except FileNotFoundError as err:
        raise ConfigError(str(err)) from None
    counters = state.get("counters") or {k: state[k] for k in ("frames", "episodes") if k in state}
    env_cfg = env_at(cfg.env, counters)
    probe = make_env(env_cfg, seed=0)
    algo = instantiate(cfg.algo, _convert_="all")(probe, device=torch.device("cpu"))
    if hasattr(algo, "seed_state"):  # an off-policy algorithm: the run's seed, alone
        algo = SeedView(algo)
    fit_state(algo.load_state_dict, state.get("algo"), f"{run_dir}'s {which}.pt")
    probe.close()
    return cfg, env_cfg, algo, counters


def run(run_dir: Path, options: dict) -> dict:
    from sacrl import video

    cfg, env_cfg, algo, counters = load_policy(run_dir, options["ckpt"])
    seed = options["seed"] if options["seed"] is not None else cfg.seed + EVAL_SEED_OFFSET
    out = Path(options["out"] or run_dir / "eval" / options["ckpt"])
    out.mkdir(parents=True, exist_ok=True)
    env = make_env(env_cfg, seed=seed)
    info_keys = dict(cfg.env.get("info_keys") or {})
    start = time.perf_counter()
    stats = evaluate(env, algo.policy, options["episodes"], seed, info_keys)
    env.close()
    videos = []
    if options["video"]:
        for i in range(options["video_episodes"]):
            path, ret, n = video.record(
                env_cfg,
                algo.policy,
                seed + i,
                out / f"episode_{i}.mp4",
                options["width"],
                options["height"],
                options["progress"],
            )
            videos.append({"path": str(path), "return": ret, "frames": n})
    summary = {
        "run_dir": str(run_dir),
        "checkpoint": options["ckpt"],
        "checkpoint_frames": counters.get("frames"),
        "episodes": options["episodes"],
        "seed": seed,
        "env": env_cfg.get("name"),
        "stats": stats,
        "videos": videos,
        "wall_s": time.perf_counter() - start,
    }
    (out / "evaluation.json").write_text(json.dumps(summary, indent=1))
    return summary


def main(argv: list[str] | None = None) -> int:
    try:
        run_dir, options = parse_args(list(sys.argv[1:] if argv is None else argv))
        summary = run(run_dir, options)
    except ConfigError as err:
        print(f"sacrl.evaluate: error: {err}", file=sys.stderr)
        return 2
    s = summary["stats"]
    print(
        f"sacrl.evaluate: {summary['episodes']} episodes at frame "
        f"{summary['checkpoint_frames']}: return {s['eval/return_mean']:.2f} "
        f"+- {s['eval/return_std']:.2f}"
    )
    for v in summary["videos"]:
        print(f"sacrl.evaluate: video {v['path']} ({v['frames']} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
