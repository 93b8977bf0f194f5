"""Whole runs with tiny budgets: files written, resume is exact, seeds reproduce."""

from __future__ import annotations

import sys

import pytest
import torch

from sacrl import checkpoint as ckpt
from sacrl.run import train
from tests.conftest import make_cfg
from tests.helpers import flat_params, rows, without_final_eval


@pytest.mark.parametrize("env", ["reacher", "ant"])
def test_tiny_run_writes_metrics_checkpoint_and_logger_files(env, tmp_path):
    cfg = make_cfg(f"env={env}", "logger=[tensorboard,wandb]")
    summary = train(cfg, tmp_path)
    assert summary["status"] == "done" and summary["frames"] == 300
    table = rows(tmp_path)
    assert [int(r["frames"]) for r in table] == [100, 150, 200, 300]
    evals = [r for r in table if r["eval/return_mean"]]
    assert [int(r["frames"]) for r in evals] == [150, 300]
    assert float(table[-1]["train/loss_qvalue"]) > 0 and float(table[-1]["train/alpha"]) > 0
    assert int(table[-1]["updates"]) == 300 - 100 + 50  # updates start at 100 frames
    assert (tmp_path / "config.yaml").exists()
    assert ckpt.load(tmp_path / "ckpt" / ckpt.LAST)["counters"]["frames"] == 300
    assert (tmp_path / "ckpt" / ckpt.BEST).exists()
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))
    assert list((tmp_path / "wandb").glob("offline-run-*/run-*.wandb"))


def test_same_seed_gives_identical_metrics(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    train(make_cfg("seed=3"), a)
    train(make_cfg("seed=3"), b)
    assert rows(a) == rows(b)
    assert torch.equal(flat_params(a), flat_params(b))
    c = tmp_path / "c"
    train(make_cfg("seed=4"), c)
    assert rows(c) != rows(a)


@pytest.mark.parametrize("env", ["reacher", pytest.param("ant", marks=pytest.mark.slow)])
def test_resume_continues_exactly(env, tmp_path):
    """N frames + resume + N frames == 2N frames: parameters and every log point.

    The split falls mid-episode (175 frames; Reacher episodes are 50 long), and a row
    logged after the last checkpoint (as a crash would leave it) is dropped on resume.
    """
    common = [f"env={env}", "offpolicy.frames_per_batch=25"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    train(make_cfg(*common, "total_frames=350"), whole)
    train(make_cfg(*common, "total_frames=175"), split)
    assert ckpt.load(split / "ckpt" / ckpt.LAST)["counters"]["frames"] == 175
    with open(split / "metrics.csv", "a") as f:
        f.write("250,1,1,1.0\n")
    train(make_cfg(*common, "total_frames=350", f"resume={split}"), split)
    assert without_final_eval(rows(split), 175) == rows(whole)
    assert torch.equal(flat_params(split), flat_params(whole))


@pytest.mark.parametrize(
    "name,module", [("wandb", "wandb"), ("tensorboard", "torch.utils.tensorboard")]
)
def test_missing_logger_package_names_the_extra(name, module, tmp_path, monkeypatch):
    from sacrl.errors import MissingDependency
    from sacrl.loggers import make_loggers

    monkeypatch.setitem(sys.modules, module, None)  # import now raises ImportError
    works = rf"pip install {name} .*pip install -e '\.\[{name}\]'"
    with pytest.raises(MissingDependency, match=works):
        make_loggers({name: {}}, tmp_path, config={})
