"""The job: validate the config once, hold the run folder, keep ``status.json``, catch
Ctrl-C, SIGTERM and SIGHUP, pick the loop for the algorithm and run it.

``train(cfg, run_dir)`` is the whole job without Hydra's entry point, so tests and scripts
call it directly with a composed config. A folder that already holds a run is continued
only with ``resume=`` set; anything else refuses it.
"""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig

from sacrl import status as run_status
from sacrl.errors import ConfigError, Diverged, FolderInUse
from sacrl.loops import evolution, offpolicy
from sacrl.resuming import occupied, record_resume, refuse_occupied, resume_changes
from sacrl.rundir import held
from sacrl.schema import validate
from sacrl.signals import GracefulStop


def opener(cfg: DictConfig):
    """``opened_run(cfg, run_dir)`` of the loop that trains ``cfg.algo``."""
    return evolution.opened_run if cfg.algo.get("loop") == "evolution" else offpolicy.opened_run


def check_device(device: str) -> None:
    """The schema knows the device names; whether this machine has the device, torch does."""
    dev = torch.device(device)
    if dev.type == "cuda" and (dev.index or 0) >= torch.cuda.device_count():
        have = torch.cuda.device_count()
        rule = (
            f"this machine has {have} CUDA device{'s' * (have != 1)}"
            if have
            else "CUDA is not available on this machine"
        )
        raise ConfigError(f"runtime.device={device!r} is invalid: {rule}")
    if dev.type == "mps" and not torch.backends.mps.is_available():
        raise ConfigError(
            f"runtime.device={device!r} is invalid: MPS is not available on this machine"
        )


def _checked(cfg: DictConfig, run_dir: Path, validated: bool) -> dict | None:
    """Validate (unless the caller did), then the folder rule: a resume may change only a few
    keys (returned, to be recorded); a new run may not land in a folder that holds one."""
    resuming = bool(cfg.get("resume"))
    try:
        if not validated:
            validate(cfg)  # before anything is written: a bad config leaves no folder behind
        check_device(str(cfg.runtime.device))
    except ConfigError as err:
        if run_dir.exists() and not resuming and not occupied(run_dir):
            run_status.write_failure(run_dir, err)  # a grid job's folder (Hydra made it)
        raise
    if resuming:
        return resume_changes(run_dir, cfg)
    refuse_occupied(run_dir)
    return None


def train(cfg: DictConfig, run_dir: str | Path, validated: bool = False) -> dict:
    """Run (or, with ``resume`` set, continue) the job; returns a summary. ``validated``:
    the caller has checked ``cfg`` against the schema already (``python -m sacrl`` does,
    before Hydra makes the folder).

    ``status.json`` records how it went (see ``sacrl.status``)."""
    run_dir = Path(run_dir)
    changes = _checked(cfg, run_dir, validated)
    with held(run_dir):
        try:
            with opener(cfg)(cfg, run_dir) as loop, GracefulStop() as stop:
                if changes is not None:  # recorded once the loop holds every folder it needs
                    record_resume(run_dir, cfg, changes, loop.counters.frames)
                run_status.write(run_dir, "running", total_frames=int(cfg.total_frames))
                loop.stop_requested = stop.requested
                status = _run(loop, run_dir, cfg)
        except FolderInUse:
            raise  # a seed's folder is another process's: this run changed nothing
        except ConfigError as err:
            if changes is not None:
                raise  # a resume refused (its files disagree, its checkpoint unreadable): the
                # folder, its status included, stays as it was
            run_status.write_failure(run_dir, err)
            raise
        except SystemExit:
            raise  # a launcher's own exit after the stop (submitit's requeue): no failure
        except BaseException as err:
            run_status.write_failure(run_dir, err)
            raise
    return {
        "status": status,
        "frames": loop.counters.frames,
        "last_eval": loop.sink.last_eval,
        "run_dir": str(run_dir),
    }


def _run(loop, run_dir: Path, cfg: DictConfig) -> str:
    total = int(cfg.total_frames)
    try:
        status = loop.run()
    except Diverged as err:
        run_status.write(run_dir, "diverged", frames=err.frames, total_frames=total, error=str(err))
        return "diverged"
    rows = loop.sink.metrics.rows  # the report tells a metrics.csv cut short by this
    run_status.write(run_dir, status, frames=loop.counters.frames, total_frames=total, rows=rows)
    return status
