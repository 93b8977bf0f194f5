"""Hydra glue: find conf/, pick the run folder (new or resumed), call ``run.train``."""

from __future__ import annotations

import errno
import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict

from sacrl import cli, cli_help, grid, objective
from sacrl import status as run_status
from sacrl.errors import ConfigError, MissingDependency
from sacrl.resuming import (
    AUTO,
    auto_resume,
    branched_config,
    refuse_occupied,
    resume_changes,
    resumed_config,
)
from sacrl.schema.moved import moved_line
from sacrl.signals import stop_requested_at_startup
from sacrl.status import EXIT


def config_dir() -> str:
    """conf/ inside the installed package (a wheel) or at the top of the repository
    (an editable install)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parents[1] / "conf"):
        if (candidate / "config.yaml").exists():
            return str(candidate)
    raise FileNotFoundError(f"sacrl's conf/ not found beside {here}")


OmegaConf.register_new_resolver(
    "sacrl_run_dir",
    lambda resume, default: default if resume in (None, AUTO) else resume,
    replace=True,
)
# Part of the default run folder name: runs started in the same second on one host get
# different folders (a process id is unique among the processes running on a host).
OmegaConf.register_new_resolver("sacrl_unique", lambda: str(os.getpid()), replace=True)
# A grid job's folder, named by its overrides (grid.job_folder).
OmegaConf.register_new_resolver(
    "sacrl_job_dir",
    lambda num, overrides, sweep: grid.job_folder(int(num), list(overrides), Path(sweep)),
    replace=True,
)
OmegaConf.register_new_resolver(
    "sacrl_hydra_subdir",
    lambda resume: ".hydra" if resume in (None, AUTO) else None,
    replace=True,
)


def in_grid() -> bool:
    return HydraConfig.get().mode == RunMode.MULTIRUN


def grid_threads(launcher: DictConfig) -> int | None:
    """Torch threads for one job of a parallel grid: the cores split between the jobs a
    launcher runs at once (joblib's ``n_jobs``, -1 = one job per core), so that runs do not
    fight over cores. None for launchers that run one job at a time here."""
    n_jobs = launcher.get("n_jobs") if launcher is not None else None
    if n_jobs is None:
        return None
    from sacrl.rundir import usable_cores

    cores = usable_cores()
    n_jobs = cores if int(n_jobs) < 0 else int(n_jobs)
    return max(1, cores // max(1, n_jobs))


def grid_identity(cfg: DictConfig) -> None:
    """In a grid: split the cores between parallel jobs (unless ``runtime.threads`` is set) and
    give an offline wandb run its group (the grid) and name (the job's overrides)."""
    hc = HydraConfig.get()
    overrides = [o for o in hc.overrides.task if not o.startswith("hydra")]
    with open_dict(cfg):
        if cfg.runtime.threads is None:
            cfg.runtime.threads = grid_threads(hc.launcher)
        wandb = (cfg.get("logger") or {}).get("wandb")
        if wandb is not None:
            sweep = Path(hc.sweep.dir)
            wandb.group = wandb.get("group") or f"{sweep.parent.name}_{sweep.name}"
            wandb.name = wandb.get("name") or (",".join(overrides) or f"job{hc.job.num}")


def quiet_libraries() -> None:
    """TorchRL logs INFO lines with ANSI colour codes to stdout: they land in log files and
    cut through the progress bar (RL_LOGGING_LEVEL=INFO brings them back); PyOpenGL, loaded
    for MuJoCo's renderer, says at INFO that an optional module is missing. Warnings stay."""
    if "RL_LOGGING_LEVEL" not in os.environ:
        logging.getLogger("torchrl").setLevel(logging.WARNING)
    logging.getLogger("OpenGL").setLevel(logging.WARNING)


def check_job(config: DictConfig, overrides: list[str]) -> None:
    """A single run's config checked against the schema (a resume's: the saved one with
    ``overrides``, and the resume rules) and its folder against the occupied-folder rule,
    before Hydra makes the folder; a ``ConfigError`` names the bad key. Imports no torch."""
    from sacrl.schema import validate  # pydantic: a fifth of a second, only when checking

    cfg = OmegaConf.masked_copy(config, [k for k in config if k != "hydra"])
    if cfg.get("resume") == AUTO:
        validate(cfg)
        run_dir = Path(config.hydra.run.dir)
        if auto_resume(run_dir, cfg) == "done":
            raise AlreadyDone(run_dir)
    elif cfg.get("resume"):
        run_dir = Path(cfg.resume)
        cfg = resumed_config(run_dir, overrides)
        validate(cfg)
        resume_changes(run_dir, cfg)
    elif cfg.get("branch"):
        cfg = branched_config(cfg.branch, overrides)
        validate(cfg)
        refuse_occupied(Path(config.hydra.run.dir))
    else:
        validate(cfg)
        refuse_occupied(Path(config.hydra.run.dir))
    probe_folder(Path(config.hydra.run.dir if cfg.resume in (None, AUTO) else cfg.resume))


class AlreadyDone(Exception):
    """resume=auto on a folder whose run has finished: nothing to do."""

    def __init__(self, run_dir: Path):
        super().__init__(f"{run_dir} is done: nothing to continue")


# A write the machine refuses (a full disk, a quota, a file-size limit, a read-only or
# foreign folder): the OS's own words for its errno, and what to do.
WRITE_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM)


def write_error_line(err: OSError, run_dir: Path, started: bool) -> str | None:
    """The one line for a refused write, None for any other OSError."""
    if err.errno not in WRITE_ERRORS:
        return None
    then = (f"free space or lift the limit, then continue it with resume={run_dir}" if started
            else "give the run a folder it can write (hydra.run.dir=...)")  # fmt: skip
    return f"cannot write {err.filename or run_dir}: {os.strerror(err.errno)}; {then}"


def probe_folder(run_dir: Path) -> None:
    """Whether the run can write its folder, before Hydra writes ``.hydra/`` into it: a
    folder this check made is removed again when it cannot."""
    made = [p for p in (run_dir, *run_dir.parents) if not p.exists()]
    probe = run_dir / ".sacrl-write-check"
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        with open(probe, "wb") as f:
            f.write(bytes(1 << 16))  # a checkpoint's first blocks: a nearly full disk fails
            f.flush()
            os.fsync(f.fileno())
        probe.unlink()
    except OSError as err:
        probe.unlink(missing_ok=True)
        for folder in made:  # innermost first
            try:
                folder.rmdir()
            except OSError:
                break
        line = write_error_line(err, run_dir, started=False)
        if line is None:
            raise
        raise ConfigError(line) from None


class CheckFirst(Callback):
    """A single run's config is checked before Hydra makes its folder (``on_run_start``): a
    bad value leaves no folder, and a new run aimed at a folder that holds one does not
    overwrite that folder's ``.hydra/``. A grid's jobs are checked each in its own job (a
    failed job's folder records the error beside the others)."""

    def on_run_start(self, config: DictConfig, **kwargs) -> None:
        try:
            check_job(config, list(config.hydra.overrides.task))
        except AlreadyDone as done:
            print(f"sacrl: {done}", flush=True)
            sys.exit(0)
        except ConfigError as err:
            print(f"sacrl: error: {err}", file=sys.stderr)
            sys.exit(EXIT["config"])


def _auto(cfg: DictConfig) -> tuple[DictConfig, Path, str]:
    """``resume=auto``: this job's folder, and whether to start it, continue it or leave it
    (a grid's jobs are checked here, a single run also before Hydra wrote anything)."""
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    mode = auto_resume(run_dir, cfg)
    with open_dict(cfg):
        cfg.resume = str(run_dir) if mode == "resume" else None
    return cfg, run_dir, mode


def _job(cfg: DictConfig) -> dict:
    if cfg.resume == AUTO:
        cfg, run_dir, mode = _auto(cfg)
        if mode == "done":
            print(f"sacrl: {run_dir} is done: nothing to continue", flush=True)
            return {"status": "done", "frames": (run_status.read(run_dir) or {}).get("frames"),
                    "last_eval": grid.final_eval(run_dir), "run_dir": str(run_dir)}  # fmt: skip
        if in_grid():
            grid_identity(cfg)
    elif cfg.resume:
        run_dir = Path(cfg.resume)
        cfg = resumed_config(run_dir, list(HydraConfig.get().overrides.task))
    elif cfg.get("branch"):
        run_dir = Path(HydraConfig.get().runtime.output_dir)
        cfg = branched_config(cfg.branch, list(HydraConfig.get().overrides.task))
    else:
        run_dir = Path(HydraConfig.get().runtime.output_dir)
        if in_grid():
            grid_identity(cfg)
    print(f"sacrl: run folder {run_dir.resolve()}", flush=True)  # first: a log says where
    quiet_libraries()
    if in_grid() and grid_threads(HydraConfig.get().launcher) is not None:
        summary = grid.train_in_child(cfg, run_dir)  # a parallel grid's job (joblib)
    else:
        from sacrl import run  # torch, TorchRL, MuJoCo: seconds, after the line above

        if stop_requested_at_startup():
            raise KeyboardInterrupt  # a library's import swallowed a Ctrl-C: stop, exit 3
        quiet_libraries()  # the loggers exist now
        summary = run.train(cfg, run_dir, validated=not in_grid())  # CheckFirst did
    last = summary["last_eval"]
    print(
        f"sacrl: {summary['status']} after {summary['frames']} frames"
        + (f", last eval return {last:.2f}" if last is not None else "")
    )
    print(f"sacrl: results in {run_dir.resolve()}")
    if not in_grid():
        print(f"sacrl: next: {next_commands(run_dir, cfg)}")
    return summary


def next_commands(run_dir: Path, cfg: DictConfig) -> str:
    """What a user does with a finished run: its report, its policy, its curves."""
    where = run_dir.resolve()
    out = [f"python -m sacrl.report {where}", f"python -m sacrl.evaluate {where} video=true"]
    if "tensorboard" in (cfg.get("logger") or {}):
        out.append(f"tensorboard --logdir {where / 'tb'}")
    return " | ".join(out)


@hydra.main(config_path=config_dir(), config_name="config", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> float | None:
    """The task: its return value (``sacrl.objective``: by default the mean of the last 3
    evaluations' mean returns; None for a run that did not finish) is what a sweeper that
    optimises (``hydra/sweeper=optuna``) optimises."""
    try:
        return objective.value(_checked_job(cfg), cfg)
    except BaseException:
        if stop_requested_at_startup():  # e.g. an import that a Ctrl-C cut short
            raise KeyboardInterrupt from None
        raise


def _checked_job(cfg: DictConfig) -> dict:
    try:
        summary = _job(cfg)
    except (ConfigError, MissingDependency, ImportError) as err:
        if isinstance(err, ImportError) and "pip install" not in str(err):
            raise  # not a missing extra: a real import problem, with its traceback
        logging.getLogger("sacrl").error(str(err))
        print(f"sacrl: error: {err}", file=sys.stderr)
        if in_grid():  # its status.json says failed; the grid goes on, its exit code says so
            return {"status": "failed", "error": str(err)}
        sys.exit(EXIT["config"])
    except OSError as err:
        run_dir = Path(cfg.resume or HydraConfig.get().runtime.output_dir)
        line = write_error_line(err, run_dir, started=True)
        if line is None:
            raise
        print(f"sacrl: error: {line}", file=sys.stderr)  # status.json: failed, with the error
        if in_grid():
            return {"status": "failed", "error": line}
        sys.exit(EXIT["failed"])
    if in_grid():
        sequential = grid_threads(HydraConfig.get().launcher) is None
        if summary["status"] == "interrupted" and sequential:  # Ctrl-C or SIGTERM: the
            sys.exit(grid.stop_grid(Path(HydraConfig.get().sweep.dir)))  # whole grid stops
        return summary  # a diverged job: the grid goes on, its exit code says so
    if summary["status"] != "done":
        sys.exit(EXIT[summary["status"]])  # interrupted 3, diverged 4
    return summary


def child_job() -> None:
    """A parallel grid's job in the child process that ``grid.train_in_child`` starts: its
    config file and run folder on the command line, its end in ``status.json`` and the exit
    code."""
    spec, run_dir = sys.argv[1], Path(sys.argv[2])
    quiet_libraries()
    from sacrl import run

    quiet_libraries()
    try:
        summary = run.train(OmegaConf.load(spec), run_dir)
    except ConfigError as err:
        print(f"sacrl: error: {err}", file=sys.stderr)
        sys.exit(EXIT["config"])
    except OSError as err:
        line = write_error_line(err, run_dir, started=True)
        if line is None:
            raise
        print(f"sacrl: error: {line}", file=sys.stderr)
        sys.exit(EXIT["failed"])
    sys.exit(EXIT[summary["status"]])


def moved_key(args: list[str]) -> str | None:
    """The error line for an override of a key that moved or was removed (Hydra's own error
    says only that the key is not in the config), else None."""
    for arg in args:
        key, sep, value = arg.partition("=")
        line = moved_line(key, value) if sep else None
        if line is not None:
            return line
    return None


FOLDER_KEYS = ("resume", "branch", "init_from")


def quoted_folders(args: list[str]) -> list[str]:
    """``resume=``, ``branch=`` and ``init_from=`` values that name an existing folder or file,
    quoted for Hydra: a grid job's folder holds ``=`` and ``,`` (``algo=td3,seed=1``), which
    Hydra's grammar would read as a sweep."""
    out = []
    for arg in args:
        key, sep, value = arg.partition("=")
        path = value.split("@")[0] if key == "branch" else value
        special = any(c in value for c in ",=[]{}()'\" ")
        if sep and key in FOLDER_KEYS and special and path and Path(path).exists():
            value = value.replace("\\", "\\\\").replace("'", "\\'")
            arg = f"{key}='{value}'"
        out.append(arg)
    return out


def resume_args(args: list[str]) -> list[str]:
    """A resume's overrides of keys inside a group (``algo.workers=2``) as Hydra's
    override-or-add (``++algo.workers=2``). Hydra applies them to the default groups
    (``algo=sac``, ...) before sacrl reads the run's own config, so a key of the run's groups
    that the defaults lack (ES's ``algo.workers``) would fail there; ``resumed_config`` takes
    them as plain ``key=value`` on the saved config. Group choices (``algo=td3``), top-level
    keys and Hydra's own stay as they are."""
    if not any(a.startswith(("resume=", "branch=")) for a in args):
        return args
    return [f"++{a}" if _in_a_group(a) else a for a in args]


def _in_a_group(arg: str) -> bool:
    key, sep, _ = arg.partition("=")
    return bool(sep) and "." in key and not key.startswith(("+", "~", "-", "hydra."))


def main() -> int:
    args = sys.argv[1:]
    if "--help" in args or "-h" in args:  # sacrl's page; Hydra's own: --hydra-help
        return cli_help.show(args, Path(config_dir()))
    line = moved_key(args) or cli.unknown_key(args, Path(config_dir()))
    if line is not None:
        print(f"sacrl: error: {line}", file=sys.stderr)
        return EXIT["config"]
    sys.argv[1:] = resume_args(quoted_folders(sys.argv[1:]))
    _hydra_main()
    return grid.result()  # a grid's: non-zero when one of its jobs did not finish
