"""The job: validate the config once, keep ``status.json``, catch Ctrl-C and SIGTERM, pick
the loop for the algorithm and run it.

``train(cfg, run_dir)`` is the whole job without Hydra's entry point, so tests and scripts
call it directly with a composed config.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from sacrl import status as run_status
from sacrl.errors import ConfigError
from sacrl.loops import evolution, offpolicy
from sacrl.signals import GracefulStop
from sacrl.validate import validate


def opener(cfg: DictConfig):
    """``opened_run(cfg, run_dir)`` of the loop that trains ``cfg.algo``."""
    return evolution.opened_run if cfg.algo.get("loop") == "evolution" else offpolicy.opened_run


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
    try:
        with opener(cfg)(cfg, run_dir) as loop, GracefulStop() as stop:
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
