"""Sweeps that optimise: the task returns ``sacrl.objective``'s value, Optuna's sweeper
(``hydra/sweeper=optuna``, from hydra-optuna-sweeper) tunes on it, and a trial that does not
finish is a failed trial, not a number."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from sacrl import objective
from sacrl.metrics import MetricsFile
from tests.conftest import TINY
from tests.helpers import sacrl


def _metrics(folder: Path, evals: list[float]) -> None:
    folder.mkdir(parents=True)
    metrics = MetricsFile(folder / "metrics.csv")
    for i, value in enumerate(evals):
        metrics.log({"frames": 100 * (i + 1), "train/loss_actor": 1.0})
        metrics.log({"frames": 100 * (i + 1), "eval/return_mean": value})
    metrics.close()


def test_the_objective_is_the_mean_of_the_last_evaluations_over_a_seed_groups_seeds(tmp_path):
    cfg = OmegaConf.create({"objective": {"metric": "eval/return_mean", "last": 2}})
    _metrics(tmp_path / "lone", [-9.0, -5.0, -3.0])
    lone = {"status": "done", "run_dir": str(tmp_path / "lone")}
    assert objective.value(lone, cfg) == -4.0  # (-5 - 3) / 2
    group = tmp_path / "group"
    _metrics(group / "seed0", [-8.0, -6.0, -2.0])
    _metrics(group / "seed1", [-1.0, -7.0, -9.0])
    (group / "seed_group.json").write_text("{}")
    assert objective.value({"status": "done", "run_dir": str(group)}, cfg) == -6.0  # (-4 - 8) / 2


@pytest.mark.parametrize("status", ["diverged", "failed", "interrupted"])
def test_a_run_that_did_not_finish_returns_nothing_for_optuna_to_count_as_failed(tmp_path, status):
    _metrics(tmp_path / "r", [-3.0])
    cfg = OmegaConf.create({})
    assert objective.value({"status": status, "run_dir": str(tmp_path / "r")}, cfg) is None
    _metrics(tmp_path / "nan", [float("nan")])
    assert objective.value({"status": "done", "run_dir": str(tmp_path / "nan")}, cfg) is None


@pytest.mark.slow  # about 40 s: four trials
def test_a_four_trial_optuna_sweep_names_its_best_trial_and_records_a_diverged_one(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")
    sweep = tmp_path / "s"
    out = sacrl(
        "-m", "+experiment=reacher_sweep", *TINY, "eval.every=100", "runtime.seeds_per_process=1",
        "hydra.sweeper.n_trials=4",
        # the search space's lr, from the command line, with a value that diverges (TPE's
        # first trials are random, seeded: the seed below draws both values in four trials)
        "algo.lr=choice(0.0003,1e30)", "hydra.sweeper.sampler.seed=1",
        f"hydra.sweep.dir={sweep}", cwd=tmp_path,
    )  # fmt: skip
    jobs = json.loads((sweep / "grid.json").read_text())["jobs"]
    assert sorted(j["status"] for j in jobs).count("diverged") >= 1, jobs
    assert any(j["status"] == "done" for j in jobs), jobs
    assert out.returncode == 4  # the grid's exit code says a job diverged
    assert "Failed experiment" in out.stderr + out.stdout  # Optuna recorded it as failed
    best = OmegaConf.load(sweep / "optimization_results.yaml")
    scores = {}
    for job in jobs:
        if job["status"] == "done":
            value = objective.value({"status": "done", "run_dir": job["folder"]},
                                    OmegaConf.create({}))  # fmt: skip
            scores[value] = job["overrides"]
    assert best.best_value == max(scores)
    chosen = scores[max(scores)]
    assert f"algo.lr={best.best_params['algo.lr']}" in chosen
    assert f"algo.tau={best.best_params['algo.tau']}" in chosen
    assert best.best_params["algo.lr"] == 0.0003
