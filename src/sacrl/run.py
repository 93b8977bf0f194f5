"""Build the parts of a run from its config and hand them to a loop.

``train(cfg, run_dir)`` is the whole job without Hydra's entry point, so tests and scripts
call it directly with a composed config.
"""

from __future__ import annotations

import logging
import os
import random
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType

from sacrl import checkpoint as ckpt
from sacrl import status as run_status
from sacrl.envs import make_env, make_train_env
from sacrl.errors import ConfigError
from sacrl.loggers import make_loggers
from sacrl.metrics import MetricsFile
from sacrl.offpolicy import OffPolicyLoop, Schedule
from sacrl.progress import Progress
from sacrl.schedules import make_switches, start_config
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
        self.video_dir = run_dir / "videos" if cfg.get("eval_video") else None
        self.video_seed = cfg.seed + EVAL_SEED_OFFSET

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

    def eval_video(self, env, policy, frames: int) -> None:
        """With ``eval_video=true``: one deterministic episode of the evaluation env (made
        with ``eval_render_size``) as ``videos/eval_<frames>.mp4``, also sent to the
        loggers that take videos (wandb). Evaluation reseeds its env, so this extra
        episode changes no later evaluation."""
        if self.video_dir is None:
            return
        from sacrl.video import record_rollout

        path = self.video_dir / f"eval_{frames:09d}.mp4"
        path, _, _ = record_rollout(env, policy, self.video_seed, path)
        for logger in self.loggers:
            if hasattr(logger, "log_video"):
                logger.log_video(path, step=frames)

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


def usable_cores() -> int:
    """The cores this process may run on (a SLURM or taskset allocation, not the node's)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def set_threads(threads: int | None) -> None:
    torch.set_num_threads(int(threads) if threads else usable_cores())


def eval_render_size(cfg: DictConfig) -> tuple[int, int] | None:
    """(width, height) for the evaluation env when evaluation videos are on."""
    return tuple(cfg.get("video_size") or (320, 240)) if cfg.get("eval_video") else None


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
        info_keys=dict(cfg.env.get("info_keys") or {}),
    )


def make_buffer(cfg: DictConfig, device) -> TensorDictReplayBuffer:
    return TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.buffer_size, device=device))


def make_algo(cfg: DictConfig):
    """env, device -> the algorithm of ``cfg.algo``."""
    return instantiate(cfg.algo, _convert_="all")


def build_loop(
    cfg: DictConfig, run_dir: Path, sink, frames_done: int = 0, algo_factory=None
) -> OffPolicyLoop:
    """The loop of one run; ``algo_factory(env, device)`` builds its algorithm (by default
    from ``cfg.algo``; a seed group passes its seeds' views)."""
    device = torch.device(cfg.device)
    env_cfg = start_config(cfg.env)  # every leg working until a scheduled switch
    train_env = make_train_env(env_cfg, seed=cfg.seed, workers=cfg.get("env_workers", 1))
    eval_env = make_env(
        env_cfg, seed=cfg.seed + EVAL_SEED_OFFSET, device="cpu", render_size=eval_render_size(cfg)
    )
    # Shapes from the unbatched eval env: a ParallelEnv's specs lead with the worker dim.
    algo = (algo_factory or make_algo(cfg))(eval_env, device=device)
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
        switches=make_switches(cfg.env, [train_env, eval_env]),
    )


def init_from(algo, path: str | Path) -> Path:
    """Start ``algo`` from another run's algorithm state (issue 4: train 4 legs, go on with 3).

    All of ``ckpt["algo"]`` is loaded: networks, targets, temperature and the optimisers'
    moments, as if that run's training simply went on (the mid-run leg switch keeps them
    too; and the Algo interface has no per-part state to leave the optimisers out without
    per-algorithm code). Buffer, counters, env and RNG stay fresh.
    """
    try:
        file = ckpt.find_checkpoint(path)
        state = ckpt.load(file)
    except (FileNotFoundError, OSError, RuntimeError) as err:
        raise ConfigError(f"init_from={str(path)!r} is invalid: {err}") from None
    if not isinstance(state, dict) or "algo" not in state:
        raise ConfigError(f"init_from={str(path)!r} is invalid: {file} holds no algo state")
    try:
        algo.load_state_dict(state["algo"])
    except (RuntimeError, KeyError, ValueError, TypeError) as err:
        raise ConfigError(
            f"init_from={str(path)!r} is invalid: its algo state does not fit this run's "
            f"algorithm and env (another algo, network sizes or env shapes?): {_reason(err)}"
        ) from None
    return file


def _reason(err: Exception) -> str:
    """The telling line of a load_state_dict error (torch lists every mismatch)."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    telling = [line for line in lines if "size mismatch" in line or "key" in line.lower()]
    return f"{type(err).__name__}: {(telling or lines or [''])[0]}"[:300]


def start_loop(
    cfg: DictConfig, run_dir: Path, sink, state: dict | None, algo_factory=None
) -> OffPolicyLoop:
    """The loop, resumed from ``state`` (a checkpoint of this run folder) or, when there is
    none, started from ``cfg.init_from``'s networks: resume wins."""
    frames_done = state["counters"]["frames"] if state else 0
    loop = build_loop(cfg, run_dir, sink, frames_done, algo_factory)
    try:
        if state is not None:
            loop.load_state_dict(state)
            log.info("resumed %s at frame %d", run_dir, frames_done)
        elif cfg.get("init_from"):
            log.info("networks from %s", init_from(loop.algo, cfg.init_from))
    except BaseException:
        loop.collector.shutdown()
        raise
    return loop


def prepare_run(cfg: DictConfig, run_dir: str | Path) -> tuple[Path, dict | None, Sink]:
    """What every loop does first: validate, make the folder and its config.yaml, set
    threads and seeds, load ``ckpt/last.pt`` if there is one (a resume), open the Sink."""
    validate(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / "config.yaml").exists():
        OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    set_threads(cfg.get("threads"))
    seed_everything(cfg.seed)
    last = run_dir / "ckpt" / ckpt.LAST
    state = ckpt.load(last) if last.exists() else None
    return run_dir, state, Sink(run_dir, cfg, state["counters"]["frames"] if state else 0)


@contextmanager
def opened_run(cfg: DictConfig, run_dir: str | Path) -> Iterator[OffPolicyLoop]:
    """The loop of ``run_dir`` (new, or resumed from its checkpoint), ready to ``run()``;
    its envs (worker processes too) and metrics file are closed on exit."""
    run_dir, state, sink = prepare_run(cfg, run_dir)
    try:
        loop = start_loop(cfg, run_dir, sink, state)
        try:
            yield loop
        finally:
            loop.collector.shutdown()
    finally:
        sink.close()


def train(cfg: DictConfig, run_dir: str | Path) -> dict:
    """Run (or resume, when ``run_dir`` holds a checkpoint) the job; returns a summary.

    ``status.json`` records how it went (see ``sacrl.status``)."""
    run_dir = Path(run_dir)
    try:
        validate(cfg)  # before anything is written: a bad config leaves no folder behind
    except ConfigError as err:
        if run_dir.exists():  # a grid job's folder (Hydra made it): record the failure
            run_status.write_failure(run_dir, err)
        raise
    run_status.write(run_dir, "running", total_frames=int(cfg.total_frames))
    opened = opened_run
    if cfg.algo.get("loop") == "evolution":  # algo=es: the population loop (issue 6)
        from sacrl.evolution import opened_run as opened
    elif int(cfg.get("seeds_per_process") or 1) > 1:  # K seeds, one stacked update (issue 8)
        from sacrl.seed_group import opened_group as opened
    try:
        with opened(cfg, run_dir) as loop, GracefulStop() as stop:
            loop.stop_requested = stop.requested
            status = loop.run()
    except BaseException as err:
        run_status.write_failure(run_dir, err)
        raise
    run_status.write(
        run_dir, status, frames=loop.counters.frames, total_frames=int(cfg.total_frames)
    )
    return {
        "status": status,
        "frames": loop.counters.frames,
        "last_eval": loop.sink.last_eval,
        "run_dir": str(run_dir),
    }
