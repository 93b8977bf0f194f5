"""Shared fixtures: compose sacrl's config the way the CLI does, with tiny budgets."""

from __future__ import annotations

import os

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from sacrl.app import config_dir

torch.set_num_threads(1)
os.environ.setdefault("WANDB_SILENT", "true")

TINY = [
    "total_frames=300",
    "offpolicy.init_random_frames=100",
    "offpolicy.frames_per_batch=50",
    "offpolicy.batch_size=32",
    "offpolicy.buffer_size=1000",
    "offpolicy.log_every=100",
    "eval.every=150",
    "eval.episodes=2",
    "ckpt_every=150",
    "algo.hidden_sizes=[32,32]",
    "runtime.threads=1",
    "progress=false",
]


def make_cfg(*overrides: str, tiny: bool = True):
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose("config", overrides=[*(TINY if tiny else []), *overrides])


@pytest.fixture
def cfg_factory():
    return make_cfg


def metrics_rows(run_dir) -> list[dict[str, str]]:
    """metrics.csv as a list of rows (strings; empty = not logged on that row)."""
    import csv

    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))
