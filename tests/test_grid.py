"""Seed grids (issue 7): basic and joblib launchers, a failing member, wandb per member,
the SLURM preset, and ``sacrl.report`` on a grid checked against its metrics.csv files."""

from __future__ import annotations

import csv
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from sacrl.app import config_dir
from sacrl.report import make_report
from sacrl.rundir import usable_cores
from tests.conftest import TINY
from tests.helpers import sacrl

GRID = ["algo=sac,td3", "seed=0,1"]


def members(sweep: Path) -> list[Path]:
    return sorted(p for p in sweep.iterdir() if (p / ".hydra" / "overrides.yaml").exists())


def last_eval(run_dir: Path) -> float:
    with open(run_dir / "metrics.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["eval/return_mean"]]
    return float(rows[-1]["eval/return_mean"])


def config_value(run_dir: Path, key: str) -> str:
    for line in (run_dir / "config.yaml").read_text().splitlines():
        if line.startswith(f"{key}:"):
            return line.split(":", 1)[1].strip()
    raise KeyError(key)


@pytest.fixture(scope="module")
def basic_grid(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("basic")
    out = sacrl("-m", *GRID, *TINY, f"hydra.sweep.dir={tmp / 'grid'}", cwd=tmp)
    assert out.returncode == 0, out.stderr[-3000:]
    return tmp / "grid"


def test_basic_grid_leaves_one_finished_folder_per_member(basic_grid):
    runs = members(basic_grid)
    assert len(runs) == 4
    # each folder named by what varies between the jobs, not by a number
    assert {r.name for r in runs} == {f"algo={a},seed={s}" for a in ("sac", "td3") for s in (0, 1)}
    combos = {
        (config_value(r, "seed"), (r / ".hydra" / "overrides.yaml").read_text()) for r in runs
    }
    assert len(combos) == 4
    for run in runs:
        assert json.loads((run / "status.json").read_text())["status"] == "done"
        assert (run / "metrics.csv").exists() and (run / "ckpt" / "last.pt").exists()


def test_report_groups_by_algo_and_matches_the_metrics_files(basic_grid, tmp_path):
    record = make_report([basic_grid], tmp_path)
    by_label = {g["group"]: g for g in record["groups"]}
    assert set(by_label) == {"sac on reacher", "td3 on reacher"}
    for run_dirs in (
        [r for r in members(basic_grid) if "algo=sac" in _overrides(r)],
        [r for r in members(basic_grid) if "algo=td3" in _overrides(r)],
    ):
        label = "sac on reacher" if "algo=sac" in _overrides(run_dirs[0]) else "td3 on reacher"
        group = by_label[label]
        finals = [last_eval(r) for r in run_dirs]
        assert sorted(group["seeds"]) == [0, 1] and group["n"] == 2
        assert group["mean"] == pytest.approx(statistics.mean(finals))
        assert group["std"] == pytest.approx(statistics.stdev(finals))
        assert min(finals) <= group["ci_low"] <= group["mean"] <= group["ci_high"] <= max(finals)
        assert group["iqm"] is None  # fewer than 5 seeds
    text = (tmp_path / "report.md").read_text()
    assert "sac on reacher" in text and "td3 on reacher" in text
    assert (tmp_path / "report.html").read_text().startswith("<!doctype html>")
    for png in ("return_frames.png", "return_wall.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert record["left_out"] == []


def _overrides(run_dir: Path) -> str:
    return (run_dir / ".hydra" / "overrides.yaml").read_text().replace("- ", "")


@pytest.mark.slow  # about 25 s; CI runs it with the slow tests
def test_joblib_grid_runs_in_parallel_with_the_cores_split(tmp_path):
    out = sacrl(
        "-m",
        *GRID,
        *[o for o in TINY if not o.startswith("runtime.threads")],
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={tmp_path / 'g'}",
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    runs = members(tmp_path / "g")
    assert len(runs) == 4
    for run in runs:
        assert json.loads((run / "status.json").read_text())["status"] == "done"
        threads = OmegaConf.load(run / "config.yaml").runtime.threads
        assert threads == max(1, usable_cores() // 2)


def test_a_failed_member_is_recorded_and_the_others_finish(tmp_path):
    out = sacrl(
        # after TINY, which sets batch_size too (the last value wins)
        "-m",
        *TINY,
        "seed=0",
        "offpolicy.batch_size=32,0",
        f"hydra.sweep.dir={tmp_path / 'g'}",
        cwd=tmp_path,
    )
    assert out.returncode == 1 and "Traceback" not in out.stderr  # a job of it failed
    good, bad = (tmp_path / "g" / f"offpolicy.batch_size={n}" for n in (32, 0))
    summary = json.loads((tmp_path / "g" / "grid.json").read_text())["jobs"]
    assert [(j["job"], j["status"]) for j in summary] == [(0, "done"), (1, "failed")]
    assert "offpolicy.batch_size=0" in summary[1]["overrides"]
    assert "| 1 |" in (tmp_path / "g" / "grid.md").read_text()
    assert json.loads((good / "status.json").read_text())["status"] == "done"
    failure = json.loads((bad / "status.json").read_text())
    assert failure["status"] == "failed" and "offpolicy.batch_size=0" in failure["error"]
    record = make_report([tmp_path / "g"], tmp_path / "report")
    assert [g["n"] for g in record["groups"]] == [1]
    assert len(record["left_out"]) == 1 and "offpolicy.batch_size=0" in record["left_out"][0]["why"]
    assert "offpolicy.batch_size=0" in (tmp_path / "report" / "report.md").read_text()


def test_a_grid_with_a_diverged_job_exits_non_zero_and_its_summary_says_so(tmp_path):
    sweep = f"hydra.sweep.dir={tmp_path / 'g'}"
    out = sacrl("-m", *TINY, "eval.every=0", "algo.lr=3e-4,1e30", sweep, cwd=tmp_path)
    assert out.returncode == 4, out.stderr[-2000:]
    jobs = json.loads((tmp_path / "g" / "grid.json").read_text())["jobs"]
    assert [j["status"] for j in jobs] == ["done", "diverged"]
    assert "| diverged |" in (tmp_path / "g" / "grid.md").read_text()


@pytest.mark.slow  # about 25 s each
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["sigterm", "ctrl-c"])
def test_a_signal_stops_a_sequential_grid_with_the_remaining_jobs_not_started(tmp_path, sig):
    sweep = tmp_path / "g"
    args = [*TINY, "total_frames=200000", "ckpt_every=0", f"hydra.sweep.dir={sweep}"]
    proc = subprocess.Popen([sys.executable, "-m", "sacrl", "-m", "seed=0,1,2", *args],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    deadline = time.time() + 120
    while not (sweep / "seed=0" / "metrics.csv").exists() and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 3, stderr[-2000:]
    assert not (sweep / "seed=1").exists() and not (sweep / "seed=2").exists()
    jobs = json.loads((sweep / "grid.json").read_text())["jobs"]
    assert [j["status"] for j in jobs] == ["interrupted", "not started", "not started"]
    assert all(f"seed={i}" in j["overrides"] for i, j in enumerate(jobs))
    assert "| 1 | seed=1 | not started |" in (sweep / "grid.md").read_text()  # what varies
    assert json.loads((sweep / "seed=0" / "status.json").read_text())["status"] == "interrupted"


@pytest.mark.slow  # about 40 s
def test_a_joblib_job_killed_with_sigkill_is_recorded_and_the_others_finish(tmp_path):
    sweep = tmp_path / "g"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sacrl", "-m", "seed=0,1,2", *TINY, "total_frames=3000",
         "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.time() + 120
    while not (sweep / "seed=0" / "metrics.csv").exists() and time.time() < deadline:
        time.sleep(0.1)
    holder = (sweep / "seed=0" / ".lock").read_text().split()  # "pid <n> on <host> since ..."
    os.kill(int(holder[1]), signal.SIGKILL)  # the process that holds the run: the OOM
    _, stderr = proc.communicate(timeout=600)  # killer's pick
    assert proc.returncode == 1, stderr[-2000:]
    jobs = json.loads((sweep / "grid.json").read_text())["jobs"]
    assert [j["status"] for j in jobs] == ["killed", "done", "done"]
    assert "SIGKILL" in json.loads((sweep / "seed=0" / "status.json").read_text())["error"]


def test_a_job_left_running_by_a_dead_process_is_summarised_as_killed(tmp_path):
    from sacrl import status as run_status
    from sacrl.grid import job_row
    from sacrl.rundir import held

    run_status.write(tmp_path, "running", total_frames=10)
    with held(tmp_path):  # a live process holds it
        assert job_row(0, ["seed=0"], tmp_path)["status"] == "running"
    assert job_row(0, ["seed=0"], tmp_path)["status"] == "killed"  # nobody does
    assert job_row(1, ["seed=1"], tmp_path / "seed=1")["status"] == "not started"


@pytest.mark.slow  # about 20 s; CI runs it with the slow tests
def test_wandb_grid_leaves_one_offline_run_per_member(tmp_path):
    out = sacrl(
        "-m",
        "seed=0,1",
        *TINY,
        "logger=wandb",
        f"hydra.sweep.dir={tmp_path / 'g'}",
        cwd=tmp_path,
        env={"WANDB_MODE": "offline", "WANDB_SILENT": "true"},
    )
    assert out.returncode == 0, out.stderr[-3000:]
    runs = members(tmp_path / "g")
    groups, names = set(), set()
    for run in runs:
        assert len(list((run / "wandb").glob("offline-run-*"))) == 1
        text = (run / "config.yaml").read_text()
        groups.add(text.split("group:", 1)[1].split("\n", 1)[0].strip())
        names.add(text.split("name: ", 2)[-1].split("\n", 1)[0].strip())
    assert len(groups) == 1 and groups != {"null"}  # one group: the grid
    assert len(names) == 2 and all("seed=" in n for n in names)  # named from its overrides


def test_slurm_preset_composes():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith("SlurmLauncher")
    assert cfg.hydra.launcher.cpus_per_task >= 1
