"""Build the parts of a run from its config and hand them to a loop.

``train(cfg, run_dir)`` is the whole job without Hydra's entry point, so tests and scripts
call it directly with a composed config.
"""

from __future__ import annotations

import logging
import os
import random
from pathlib import Path

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType

from sacrl import checkpoint as ckpt
from sacrl.envs import make_env
from sacrl.loggers import make_loggers
from sacrl.metrics import MetricsFile
from sacrl.offpolicy import OffPolicyLoop, Schedule
from sacrl.progress import Progress
from sacrl.signals import GracefulStop
from sacrl.validate import validate

log = logging.getLogger("sacrl")
EVAL_SEED_OFFSET = 10_000  # the evaluation env's seed is seed + this


class Sink:
    """Where log points go: metrics.csv, each logger, the progress bar, the job log."""

    def __init__(self, run_dir: Path, cfg: DictConfig, initial_frames: int):
        self.metrics = MetricsFile(run_dir / "metrics.csv")
        self.metrics.truncate_after(initial_frames)
        config = OmegaConf.to_container(cfg, resolve=True)
        self.loggers = make_loggers(config.get("logger"), run_dir, config)
        self.bar = Progress(cfg.total_frames, initial_frames, cfg.get("progress", "auto"))
        self.last_eval: float | None = None

    def row(self, row: dict) -> None:
        self.metrics.log(row)
        for logger in self.loggers:
            logger.log(row, step=row["frames"])
        if "eval/return_mean" in row:
            self.last_eval = row["eval/return_mean"]
            msg = (
                f"frames {row['frames']}: eval return {row['eval/return_mean']:.2f} "
                f"+- {row['eval/return_std']:.2f}"
            )
            if self.bar.bar is not None:
                self.bar.bar.write(msg)
            else:
                log.info(msg)

    def progress(self, frames: int, eval_return: float | None) -> None:
        self.bar.update(frames, eval_return)

    def close(self) -> None:
        self.bar.close()
        self.metrics.close()
        for logger in self.loggers:
            logger.close()


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def set_threads(threads: int | None) -> None:
    torch.set_num_threads(int(threads) if threads else (os.cpu_count() or 1))


def make_schedule(cfg: DictConfig) -> Schedule:
    return Schedule(
        total_frames=cfg.total_frames,
        init_random_frames=cfg.init_random_frames,
        frames_per_batch=cfg.frames_per_batch,
        utd_ratio=cfg.utd_ratio,
        batch_size=cfg.batch_size,
        log_every=cfg.log_every,
        eval_every=cfg.eval_every,
        eval_episodes=cfg.eval_episodes,
        eval_seed=cfg.seed + EVAL_SEED_OFFSET,
        ckpt_every=cfg.ckpt_every,
    )


def make_buffer(cfg: DictConfig, device) -> TensorDictReplayBuffer:
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(cfg.buffer_size, device=device), batch_size=cfg.batch_size
    )


def build_loop(cfg: DictConfig, run_dir: Path, sink, frames_done: int = 0) -> OffPolicyLoop:
    device = torch.device(cfg.device)
    train_env = make_env(cfg.env, seed=cfg.seed, device="cpu")
    eval_env = make_env(cfg.env, seed=cfg.seed + EVAL_SEED_OFFSET, device="cpu")
    algo = instantiate(cfg.algo, _convert_="all")(train_env, device=device)
    collector = Collector(
        train_env,
        algo.policy,
        frames_per_batch=cfg.frames_per_batch,
        total_frames=-1,
        init_random_frames=max(0, cfg.init_random_frames - frames_done),
        exploration_type=ExplorationType.RANDOM,
        device=device,
        storing_device="cpu",
        auto_register_policy_transforms=False,  # our policies need no env transform
        track_traj_ids=False,  # unused, and about 0.4 ms a frame
    )
    return OffPolicyLoop(
        make_schedule(cfg),
        algo,
        collector,
        make_buffer(cfg, "cpu"),
        train_env,
        eval_env,
        sink,
        run_dir / "ckpt",
    )


def train(cfg: DictConfig, run_dir: str | Path) -> dict:
    """Run (or resume, when ``run_dir`` holds a checkpoint) the job; returns a summary."""
    validate(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / "config.yaml").exists():
        OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    set_threads(cfg.get("threads"))
    seed_everything(cfg.seed)
    last = run_dir / "ckpt" / ckpt.LAST
    state = ckpt.load(last) if last.exists() else None
    frames_done = state["counters"]["frames"] if state else 0
    sink = Sink(run_dir, cfg, frames_done)
    try:
        loop = build_loop(cfg, run_dir, sink, frames_done)
        if state is not None:
            loop.load_state_dict(state)
            log.info("resumed %s at frame %d", run_dir, frames_done)
        with GracefulStop() as stop:
            loop.stop_requested = stop.requested
            status = loop.run()
        loop.collector.shutdown()
    finally:
        sink.close()
    return {
        "status": status,
        "frames": loop.counters.frames,
        "last_eval": sink.last_eval,
        "run_dir": str(run_dir),
    }
