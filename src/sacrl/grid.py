"""A grid (``python -m sacrl -m ...``) as one command: its plan and a summary of its jobs in
the sweep folder (``grid.json``, ``grid.md``: job, overrides, status, frames, final
evaluation), a stop that ends the whole grid, and an exit code that says how its jobs ended.

Hydra's callbacks carry it (``hydra.callbacks.grid`` in conf/config.yaml). The summary is
derived from the job folders each time it is written, so a job that ran in another process
(the joblib launcher) is read from its own ``status.json``; a job left ``running`` whose
folder lock nobody holds was killed.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from sacrl import status as run_status
from sacrl.objective import seeds_mean

PLAN, SUMMARY, TABLE = "grid_plan.json", "grid.json", "grid.md"
_exit = {"code": 0}  # set at the end of a grid, read by ``app.main``


def planned_jobs(config: DictConfig) -> list[list[str]] | None:
    """The overrides of each job, in Hydra's job order, for the basic sweeper (None for
    another sweeper, whose jobs are not known in advance)."""
    if "BasicSweeper" not in str(config.hydra.sweeper.get("_target_", "")):
        return None
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(list(config.hydra.overrides.task))
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


# Keys left out of a job folder's name: a relaunch with resume=auto (or another progress
# setting) finds the folders the first launch made.
UNNAMED = ("resume", "progress")
_UNSAFE = re.compile(r"[^A-Za-z0-9._,=+\-\[\]@:]")


def job_folder(num: int, overrides: list[str], sweep: Path | None = None) -> str:
    """A grid job's folder name: the overrides the grid's command line did not give as they
    are, i.e. what the sweep chose for this job (``algo=td3,seed=1`` for ``-m algo=sac,td3
    seed=0,1``; an Optuna trial's values), read from ``grid_plan.json`` in ``sweep``;
    without ``+`` prefixes (a resume's ``++``: ``app.resume_args``), sorted, the characters
    a folder name should not hold replaced and a short hash added then (or when the name is
    long); ``job<num>`` for a job the sweep chose nothing for."""
    given = {_key(o): o for o in _plan(sweep).get("command", [])} if sweep is not None else {}
    # a key's last value on the command line is the one Hydra applies: the job's override came
    # from the command as it is only when that last value is the job's (seed=0 ... seed=0,1)
    named = sorted(o.lstrip("+") for o in map(str, overrides) if given.get(_key(o)) != o
                   and _key(o) not in UNNAMED)  # fmt: skip
    raw = ",".join(named)
    if not raw:
        return f"job{num}"
    name = _UNSAFE.sub("_", raw)
    if name != raw or len(name) > 120:
        name = f"{name[:110]}~{hashlib.sha1(raw.encode()).hexdigest()[:8]}"
    return name


def _key(override: str) -> str:
    return str(override).partition("=")[0].lstrip("+~")


def _plan(sweep: Path) -> dict:
    """``grid_plan.json``: the grid's command-line overrides and (basic sweeper) its jobs."""
    try:
        plan = json.loads((Path(sweep) / PLAN).read_text())
    except (OSError, ValueError):
        return {}
    return plan if isinstance(plan, dict) else {"jobs": plan}  # a list: before 0.3.1


def train_in_child(cfg: DictConfig, run_dir: Path) -> dict:
    """A parallel grid's job, trained in a child process of the launcher's worker. A worker
    that dies takes the joblib grid down with it (loky ends every worker and the grid), so
    the process that holds the run's memory, the one the OOM killer picks, is this child:
    its death is recorded as its job's (``killed``) and the other jobs go on."""
    spec = run_dir / ".hydra" / "sacrl_job.yaml"
    spec.parent.mkdir(parents=True, exist_ok=True)
    OmegaConf.save(cfg, spec, resolve=True)
    code = "from sacrl.app import child_job; child_job()"
    rc = subprocess.run([sys.executable, "-c", code, str(spec), str(run_dir)]).returncode
    if rc < 0:  # ended by a signal it could not catch
        name = signal.Signals(-rc).name
        frames = (run_status.read(run_dir) or {}).get("frames")
        why = f"killed by {name}" + (" (kill -9, or the OOM killer)" if rc == -9 else "")
        run_status.write(run_dir, "failed", frames=frames, killed_by=name, error=why)
    status = run_status.read(run_dir) or {"status": "failed"}
    return {"status": status["status"], "frames": status.get("frames"),
            "last_eval": final_eval(run_dir), "run_dir": str(run_dir)}  # fmt: skip


def _free(run_dir: Path) -> bool:
    """Whether no process holds the run folder's lock (``rundir.held``)."""
    lock = run_dir / ".lock"
    if not lock.exists():
        return True
    with open(lock, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        fcntl.flock(f, fcntl.LOCK_UN)
        return True


def final_eval(run_dir: Path) -> float | None:
    """The last evaluation's mean return (a seed group's: the mean over its seeds)."""
    return seeds_mean(run_dir, "eval/return_mean", 1)


def job_row(num: int, overrides: list[str], run_dir: Path) -> dict:
    status = run_status.read(run_dir) if run_dir.exists() else None
    state = (status or {}).get("status") or ("not started" if not run_dir.exists() else "?")
    if (state == "running" and _free(run_dir)) or (status or {}).get("killed_by"):
        state = "killed"  # its process died without a word (kill -9, the OOM killer)
    return {
        "job": num,
        "overrides": overrides,
        "status": state,
        "frames": (status or {}).get("frames"),
        "final_eval": final_eval(run_dir),
        "error": (status or {}).get("error"),
        "folder": str(run_dir),
    }


def summarize(sweep: Path) -> list[dict]:
    """Every planned job (or, without a plan, every job folder), as the folders say now."""
    plan = _plan(sweep).get("jobs")
    if plan is None:  # a sweeper that plans as it goes (optuna): the folders made so far
        made = sorted((_job_num(p), p) for p in sweep.iterdir() if _job_num(p) is not None)
        return [job_row(num, _overrides(p), p) for num, p in made]
    return [job_row(num, o, sweep / job_folder(num, o, sweep)) for num, o in enumerate(plan)]


def _overrides(run_dir: Path) -> list[str]:
    try:
        return [str(o) for o in OmegaConf.load(run_dir / ".hydra" / "overrides.yaml")]
    except Exception:  # noqa: BLE001 - a job that failed before Hydra wrote it
        return []


def _job_num(folder: Path) -> int | None:
    """The job number Hydra gave the job of this folder (None: not a job's folder)."""
    try:
        return int(OmegaConf.load(folder / ".hydra" / "hydra.yaml").hydra.job.num)
    except Exception:  # noqa: BLE001 - not a job folder, or one Hydra never wrote
        return None


def write_summary(sweep: Path) -> list[dict]:
    """``grid.json`` and ``grid.md`` anew (each written whole, then renamed into place)."""
    rows = summarize(sweep)
    _replace(sweep / SUMMARY, json.dumps({"jobs": rows}, indent=1))
    shared = set.intersection(*(set(r["overrides"]) for r in rows)) if len(rows) > 1 else set()
    lines = [
        f"Every job: {' '.join(sorted(shared)) or '-'}",
        "",
        "| job | overrides | status | frames | final eval |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        final = "" if r["final_eval"] is None else f"{r['final_eval']:.2f}"
        own = " ".join(o for o in r["overrides"] if o not in shared)
        lines.append(f"| {r['job']} | {own} | {r['status']} | "
                     f"{r['frames'] if r['frames'] is not None else ''} | {final} |")  # fmt: skip
    _replace(sweep / TABLE, "\n".join(lines) + "\n")
    return rows


def _replace(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def exit_code(rows: list[dict]) -> int:
    """Non-zero when any job did not finish: failed or killed 1, diverged 4, stopped 3."""
    states = {r["status"] for r in rows}
    if states & {"failed", "killed", "?"}:
        return run_status.EXIT["failed"]
    if "diverged" in states:
        return run_status.EXIT["diverged"]
    if states - {"done"}:
        return run_status.EXIT["interrupted"]
    return 0


def stop_grid(sweep: Path) -> int:
    """A job stopped by a signal: the grid stops with it (the jobs after it not started, and
    said so in the summary); returns the exit code."""
    write_summary(sweep)
    return run_status.EXIT["interrupted"]


def result() -> int:
    """The exit code of the grid that just ran in this process (0 for a single run)."""
    return _exit["code"]


class _StopBetweenJobs:
    """SIGTERM or SIGHUP while no job runs (Hydra composing the next): stop the grid like
    Ctrl-C would. A running job's own handler (``signals.GracefulStop``) takes precedence."""

    def __call__(self, signum, frame):
        raise KeyboardInterrupt


class GridRecord(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        sweep = Path(str(config.hydra.sweep.dir))
        sweep.mkdir(parents=True, exist_ok=True)
        command = [str(o) for o in config.hydra.overrides.task]
        _replace(sweep / PLAN, json.dumps({"command": command, "jobs": planned_jobs(config)}))
        write_summary(sweep)
        for sig in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, _StopBetweenJobs())

    def on_job_end(self, config: DictConfig, job_return, **kwargs) -> None:
        if config.hydra.mode == RunMode.MULTIRUN:  # Hydra calls it for a single run too
            write_summary(Path(str(config.hydra.sweep.dir)))

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        sweep = Path(str(config.hydra.sweep.dir)).resolve()
        rows = write_summary(sweep)
        _exit["code"] = exit_code(rows)
        done = sum(r["status"] == "done" for r in rows)
        print(f"sacrl: grid {done} of {len(rows)} jobs done, summary in {sweep / TABLE}")
        print(f"sacrl: next: python -m sacrl.report {sweep}")
