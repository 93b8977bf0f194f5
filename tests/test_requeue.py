"""A job a cluster stops and starts again: SIGUSR1/SIGUSR2 stop it like SIGTERM, and the same
command relaunched with ``resume=auto`` continues its folder exactly, leaves a finished one
alone, starts an empty one, and refuses one that holds another config."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from sacrl import checkpoint as ckpt
from sacrl.signals import GracefulStop
from tests.conftest import TINY
from tests.helpers import algo_state, rows, sacrl, sacrl_until_checkpoint

LONG = [*TINY, "total_frames=600", "ckpt_every=100"]


@pytest.mark.parametrize("sig", [signal.SIGUSR1, signal.SIGUSR2], ids=["usr1", "usr2"])
def test_a_clusters_warning_signal_stops_the_run_like_sigterm(tmp_path, sig):
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sacrl", *TINY, "total_frames=200000", "ckpt_every=0",
         f"hydra.run.dir={run_dir}"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.time() + 120
    while not (run_dir / "metrics.csv").exists() and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 3, stderr[-2000:]
    assert 100 <= ckpt.load(run_dir / "ckpt" / ckpt.LAST)["counters"]["frames"] < 200000
    assert json.loads((run_dir / "status.json").read_text())["status"] == "interrupted"


def test_the_handler_a_launcher_installed_runs_once_the_stop_is_done():
    """submitit's own SIGUSR2 handler requeues the job: it must still run, after the loop
    has stopped (and written its checkpoint), not instead of the stop."""
    calls: list[int] = []
    before = signal.signal(signal.SIGUSR2, lambda signum, frame: calls.append(signum))
    try:
        with GracefulStop() as stop:
            signal.raise_signal(signal.SIGUSR2)
            assert stop.requested() and calls == []
        assert calls == [signal.SIGUSR2]
    finally:
        signal.signal(signal.SIGUSR2, before)


def test_resume_auto_continues_leaves_done_and_refuses_another_config(tmp_path):
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    out = sacrl(*LONG, "resume=auto", f"hydra.run.dir={whole}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]

    command = [*LONG, "resume=auto", f"hydra.run.dir={killed}"]
    proc = sacrl_until_checkpoint(command, killed, tmp_path, frames=200)
    proc.kill()  # kill -9: what a preempted node leaves
    proc.wait()
    out = sacrl(*command, cwd=tmp_path)  # the same command again
    assert out.returncode == 0, out.stderr[-2000:]
    assert rows(killed) == rows(whole)
    a, b = algo_state(killed), algo_state(whole)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    (entry,) = [json.loads(line) for line in (killed / "resumes.jsonl").read_text().splitlines()]
    assert entry["frames"] >= 200

    before = (killed / "metrics.csv").read_bytes()
    out = sacrl(*command, cwd=tmp_path)  # and once more, finished
    assert out.returncode == 0 and "is done: nothing to continue" in out.stdout
    assert (killed / "metrics.csv").read_bytes() == before

    out = sacrl(*LONG, "seed=3", "resume=auto", f"hydra.run.dir={killed}", cwd=tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "holds a run with seed=0, this command has seed=3" in out.stderr
    assert (killed / "metrics.csv").read_bytes() == before


@pytest.mark.slow  # about 40 s: two grids and a lone run
def test_a_killed_grid_relaunched_with_resume_auto_finishes_every_job(tmp_path):
    sweep, alone = tmp_path / "g", tmp_path / "alone"
    command = ["-m", "seed=0,1,2", *LONG, "resume=auto", f"hydra.sweep.dir={sweep}"]
    proc = subprocess.Popen([sys.executable, "-m", "sacrl", *command], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline, seen = time.time() + 300, 0
    while seen < 200 and time.time() < deadline:  # job 0 done, job 1 part-way
        time.sleep(0.05)
        if (sweep / "seed=1" / "ckpt" / ckpt.LAST).exists():
            seen = ckpt.load(sweep / "seed=1" / "ckpt" / ckpt.LAST)["counters"]["frames"]
    proc.kill()
    proc.wait()
    assert (
        seen >= 200
        and json.loads((sweep / "seed=0" / "status.json").read_text())["status"] == "done"
    )
    assert not (sweep / "seed=2").exists()  # killed before the third job began
    first = (sweep / "seed=0" / "metrics.csv").read_bytes()

    out = sacrl(*command, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert (sweep / "seed=0" / "metrics.csv").read_bytes() == first  # left alone
    assert "is done: nothing to continue" in out.stdout
    out = sacrl(*LONG, "seed=1", f"hydra.run.dir={alone}", cwd=tmp_path)  # job 1, unbroken
    assert out.returncode == 0, out.stderr[-2000:]
    assert rows(sweep / "seed=1") == rows(alone)
    a, b = algo_state(sweep / "seed=1"), algo_state(alone)
    assert all(torch.equal(a[k], b[k]) for k in a)
    jobs = json.loads((sweep / "grid.json").read_text())["jobs"]
    assert [j["status"] for j in jobs] == ["done", "done", "done"]  # the third started fresh


def test_the_task_returns_its_objective_for_a_sweeper(tmp_path):
    """hydra/sweeper=optuna optimises what the task returns (a callback records it): the
    mean of the last objective.last values of objective.metric."""
    repo = str(Path(__file__).resolve().parents[1])
    path = os.pathsep.join(p for p in (repo, os.environ.get("PYTHONPATH")) if p)
    run_dir, record = (
        tmp_path / "r",
        "+hydra.callbacks.returned._target_=tests.helpers.ReturnRecorder",
    )
    args = [*TINY, "eval.every=100", record, f"hydra.run.dir={run_dir}"]
    out = sacrl(*args, cwd=tmp_path, env={"PYTHONPATH": path})
    assert out.returncode == 0, out.stderr[-2000:]
    evals = [float(r["eval/return_mean"]) for r in rows(run_dir) if r["eval/return_mean"]]
    returned = json.loads((run_dir / "returned.json").read_text())
    assert len(evals) >= 3 and returned == sum(evals[-3:]) / 3


@pytest.mark.slow  # about a minute: a job stopped once, requeued, then finished
def test_a_submitit_job_signalled_and_requeued_ends_as_an_uninterrupted_one(tmp_path):
    """submitit's local executor, as on a cluster: SIGUSR2 (what a time limit or a
    preemption sends) stops the job with a checkpoint, submitit's handler requeues it, and
    the same command, run again by submitit, continues the folder (``resume=auto``)."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep, alone = tmp_path / "g", tmp_path / "alone"
    budget = [*TINY, "total_frames=3000", "ckpt_every=500"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "sacrl", "-m", "seed=0", *budget, "resume=auto",
         "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=20",
         f"hydra.sweep.dir={sweep}"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    job, deadline, seen = sweep / "job0", time.time() + 300, 0  # the sweep chose nothing
    while seen < 500 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
        if (job / "ckpt" / ckpt.LAST).exists():
            seen = ckpt.load(job / "ckpt" / ckpt.LAST)["counters"]["frames"]
    holder = (job / ".lock").read_text().split()  # "pid <n> on <host> since ..."
    os.kill(int(holder[1]), signal.SIGUSR2)
    _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr[-3000:]
    (entry,) = [json.loads(line) for line in (job / "resumes.jsonl").read_text().splitlines()]
    assert 500 <= entry["frames"] < 3000  # the requeued job continued the folder
    assert sacrl(*budget, f"hydra.run.dir={alone}", cwd=tmp_path).returncode == 0
    assert rows(job) == rows(alone)
    a, b = algo_state(job), algo_state(alone)
    assert all(torch.equal(a[k], b[k]) for k in a)
