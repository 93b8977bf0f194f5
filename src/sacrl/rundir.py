"""A run folder and the services every loop takes from it: the folder and its config.yaml,
the checkpoint to resume from, the Sink that log points go to, seeds and threads, and
``init_from`` (another run's algorithm state to start from)."""

from __future__ import annotations

import fcntl
import logging
import os
import random
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from sacrl import checkpoint as ckpt
from sacrl.branch import branch_state
from sacrl.errors import ConfigError, FolderInUse
from sacrl.loggers import make_loggers
from sacrl.metrics import MetricsFile, read_metrics
from sacrl.progress import Progress
from sacrl.resuming import config_changes, forbidden_change, without_retired
from sacrl.version import stamp

log = logging.getLogger("sacrl")
EVAL_SEED_OFFSET = 10_000  # the evaluation env's seed is seed + this


class Sink:
    """Where log points go: metrics.csv, each logger, the progress bar, the job log."""

    def __init__(self, run_dir: Path, cfg: DictConfig, initial_frames: int):
        self.metrics = MetricsFile(run_dir / "metrics.csv")
        self.metrics.truncate_after(initial_frames)
        config = OmegaConf.to_container(cfg, resolve=True)
        self.config = config
        self.keep_every = int(cfg.get("ckpt_keep_every") or 0)  # loops.common.save_checkpoint
        self.loggers = make_loggers(config.get("logger"), run_dir, config)
        self.bar = Progress(cfg.total_frames, initial_frames, cfg.get("progress", "auto"))
        self.last_eval: float | None = None
        self.video_dir = run_dir / "videos" if cfg.eval.video else None
        self.seed = cfg.seed  # named on each evaluation line: K seeds share one log
        self.video_seed = cfg.seed + EVAL_SEED_OFFSET

    def row(self, row: dict) -> None:
        self.metrics.log(row)
        for logger in self.loggers:
            logger.log(row, step=row["frames"])
        if "eval/return_mean" in row:
            self.last_eval = row["eval/return_mean"]
            msg = (
                f"seed {self.seed}, frames {row['frames']}: eval return "
                f"{row['eval/return_mean']:.2f} +- {row['eval/return_std']:.2f}"
            )
            if self.bar.bar is not None:
                self.bar.bar.write(msg)
            else:
                log.info(msg)

    def folder_state(self) -> dict:
        """What a checkpoint records of its folder, checked on resume (``check_folder``): the
        config it was trained with and how many rows metrics.csv held."""
        return {"config": self.config, "metrics_rows": self.metrics.rows}

    def eval_video(self, env, policy, frames: int) -> None:
        """With ``eval.video=true``: ``record_eval_video``, sent to the loggers too."""
        if self.video_dir is not None:
            path = record_eval_video(self.video_dir, self.video_seed, env, policy, frames)
            self.publish_video(path, frames)

    def publish_video(self, path: Path, frames: int) -> None:
        """To the loggers that take videos (wandb)."""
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


def record_eval_video(video_dir: Path, seed: int, env, policy, frames: int) -> Path:
    """One deterministic episode of the evaluation env (made with ``eval_render_size``) from
    ``seed`` as ``videos/eval_<frames>.mp4``. Evaluation reseeds its env, so this extra
    episode changes no later evaluation."""
    from sacrl.video import record_rollout

    path, _, _ = record_rollout(env, policy, seed, Path(video_dir) / f"eval_{frames:09d}.mp4")
    return path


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


def idle_cores(interval: float = 0.25) -> float | None:
    """How many of the machine's cores were idle over ``interval`` seconds (/proc/stat;
    None where there is none)."""

    def sample() -> tuple[int, int]:
        with open("/proc/stat") as f:
            values = [int(v) for v in f.readline().split()[1:]]
        return values[3] + values[4], sum(values[:8])  # idle + iowait, all but guest time

    try:
        idle0, total0 = sample()
        time.sleep(interval)
        idle1, total1 = sample()
    except (OSError, ValueError, IndexError):
        return None
    if total1 <= total0:
        return None
    return (idle1 - idle0) / (total1 - total0) * (os.cpu_count() or 1)


def default_threads() -> int:
    """``threads: null``: a torch thread per core that is idle when the run starts. A thread
    on a core another process keeps busy spins while it waits for its share and slows the
    whole update down several-fold (bench/results/threads.md)."""
    cores, idle = usable_cores(), idle_cores()
    return cores if idle is None else max(1, min(cores, round(idle)))


def set_threads(threads: int | None) -> None:
    torch.set_num_threads(int(threads) if threads else default_threads())


def eval_render_size(cfg: DictConfig) -> tuple[int, int] | None:
    """(width, height) for the evaluation env when evaluation videos are on."""
    return tuple(cfg.eval.video_size) if cfg.eval.video else None


def prepare_run(cfg: DictConfig, run_dir: str | Path) -> tuple[Path, dict | None, Sink]:
    """What every loop does first, on a validated config: make the folder and its
    config.yaml, set threads and seeds, load ``ckpt/last.pt`` if there is one (a resume),
    open the Sink."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / "config.yaml").exists():
        stamp(run_dir)
        OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    set_threads(cfg.runtime.threads)
    seed_everything(cfg.seed)
    state = ckpt.load_last(run_dir / "ckpt")
    if state is None and cfg.get("branch"):
        state = branch_state(run_dir, cfg)  # its first start: the parent's state
    elif state is None:
        _refuse_lost_checkpoint(run_dir)
    else:
        check_folder(run_dir, cfg, state)
    return run_dir, state, Sink(run_dir, cfg, state["counters"]["frames"] if state else 0)


def check_folder(run_dir: Path, cfg: DictConfig, state: dict) -> None:
    """Before a resume changes anything: the folder's files must agree with the checkpoint.
    config.yaml must hold what the checkpoint was trained with (but for the keys a resume
    may change), and metrics.csv at least the rows it held at the checkpoint."""
    saved = state.get("folder")
    if saved is None:  # a checkpoint written before it recorded its folder
        return
    changed = forbidden_change(config_changes(without_retired(saved["config"]), cfg))
    if changed is not None:
        key, was, now = changed
        raise ConfigError(
            f"{run_dir / 'config.yaml'} says {key}={now}, but ckpt/ was trained with "
            f"{key}={was}: the file was edited; put {key}: {was} back to resume (a resume "
            "may change only the keys resume= allows), or start a new run"
        )
    frames = int(state["counters"]["frames"])
    rows = _rows_up_to(run_dir / "metrics.csv", frames)
    if rows < int(saved["metrics_rows"]):
        raise ConfigError(
            f"{run_dir / 'metrics.csv'} holds {rows} rows up to frame {frames}, but ckpt/ was "
            f"saved after {saved['metrics_rows']}: it was cut, emptied or deleted; restore it "
            "to resume (nothing was changed), or start a new run"
        )


def _rows_up_to(path: Path, frames: int) -> int:
    try:
        rows = read_metrics(path)
    except FileNotFoundError:
        return 0
    return sum(1 for r in rows if (r.get("frames") or "").isdigit() and int(r["frames"]) <= frames)


def _refuse_lost_checkpoint(run_dir: Path) -> None:
    """Metrics that record training without a checkpoint to continue from: starting again
    from frame 0 would write a second run over the first one's rows."""
    metrics = run_dir / "metrics.csv"
    if not metrics.exists():
        return
    frames = [int(r["frames"]) for r in read_metrics(metrics) if (r.get("frames") or "").isdigit()]
    if frames and max(frames) > 0:
        raise ConfigError(
            f"{run_dir} has metrics up to frame {max(frames)} but no checkpoint in ckpt/ to "
            "continue from; move metrics.csv away to start it over, or use a new folder"
        )


def init_from(algo, path: str | Path) -> Path:
    """Start ``algo`` from another run's algorithm state (train 4 legs, go on with 3).

    All of ``ckpt["algo"]`` is loaded: networks, targets, temperature and the optimisers'
    moments, as if that run's training simply went on (the mid-run leg switch keeps them
    too; and the Algo interface has no per-part state to leave the optimisers out without
    per-algorithm code). Buffer, counters, env and RNG stay fresh.
    """
    try:
        file = ckpt.find_checkpoint(path)
        state = ckpt.load(file)
    except (FileNotFoundError, OSError, RuntimeError, ckpt.DamagedCheckpoint) as err:
        raise ConfigError(f"init_from={str(path)!r} is invalid: {err}") from None
    if not isinstance(state, dict) or "algo" not in state:
        raise ConfigError(f"init_from={str(path)!r} is invalid: {file} holds no algo state")
    what = f"init_from={str(path)!r} is invalid: its algo state"
    fit_state(algo.load_state_dict, state["algo"], what)
    return file


def fit_state(load, state, what: str) -> None:
    """``load(state)``, a ``load_state_dict``; a state of another algorithm, network size or
    env refused in one line that starts with ``what``."""
    try:
        load(state)
    except (RuntimeError, KeyError, ValueError, TypeError, IndexError, AttributeError) as err:
        raise ConfigError(
            f"{what} does not fit this run's algorithm and env (another algo, network sizes "
            f"or env shapes?): {_reason(err)}"
        ) from None


def _reason(err: Exception) -> str:
    """The telling line of a load_state_dict error (torch lists every mismatch)."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    telling = [line for line in lines if "size mismatch" in line or "key" in line.lower()]
    return f"{type(err).__name__}: {(telling or lines or [''])[0]}"[:300]


# -- one process, one run, one folder ------------------------------------------------------
LOCK = ".lock"


@contextmanager
def held(run_dir: Path) -> Iterator[None]:
    """Hold ``run_dir`` for this process: an OS lock (``flock``) on ``run_dir/.lock``, which
    the kernel releases when the process dies, however it dies, so no stale lock remains.
    A second process stops with one line naming the holder."""
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / LOCK, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise FolderInUse(
                f"{run_dir} is in use by {holder}: one process per run folder"
            ) from None
        f.seek(0)
        f.truncate()
        started = time.strftime("%Y-%m-%dT%H:%M:%S")
        f.write(f"pid {os.getpid()} on {socket.gethostname()} since {started}\n")
        f.flush()
        yield
