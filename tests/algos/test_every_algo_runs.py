"""Every algo in conf/algo trains a tiny job (es on every env) and saves and loads its state."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.app import config_dir
from sacrl.envs import make_env
from sacrl.run import train
from tests.algos.reference import fixed_batch
from tests.conftest import make_cfg
from tests.helpers import OPTIONAL_ENVS, build_algo, update_once

ALGOS = sorted(p.stem for p in (Path(config_dir()) / "algo").glob("*.yaml") if p.stem != "es")
ENVS = sorted(p.stem for p in (Path(config_dir()) / "env").glob("*.yaml"))


@pytest.mark.parametrize("env", ["reacher", "ant"])
@pytest.mark.parametrize("algo", ALGOS)
def test_tiny_job_runs(algo, env, tmp_path):
    summary = train(make_cfg(f"algo={algo}", f"env={env}", "eval.episodes=1"), tmp_path)
    assert summary["status"] == "done" and summary["frames"] == 300
    with open(tmp_path / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert int(rows[-1]["frames"]) == 300
    critic = rows[-1].get("train/loss_qvalue") or rows[-1]["train/loss_value"]  # DDPG: Q(s, a)
    assert float(critic) > 0
    assert rows[-1]["eval/return_mean"]


@pytest.mark.parametrize("env", ENVS)
def test_es_tiny_job_runs(env, tmp_path):
    """algo=es (its own loop, tests/test_es_loop.py): 2 generations of 4 members, 20 steps."""
    if env in OPTIONAL_ENVS:
        pytest.importorskip(OPTIONAL_ENVS[env])
    cfg = make_cfg(
        "algo=es",
        f"env={env}",
        "algo.population=4",
        "eval.every=80",  # a generation is at most 4 x 20 frames
        "env.max_episode_steps=20",
        "total_frames=160",
        "eval.episodes=1",
    )
    summary = train(cfg, tmp_path)
    assert summary["status"] == "done" and summary["frames"] >= 160
    with open(tmp_path / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert int(rows[-1]["frames"]) == summary["frames"] and rows[-1]["train/fitness_mean"]
    assert any(r["eval/return_mean"] for r in rows) and float(rows[1]["train/update_norm"]) > 0
    assert [int(r["generation"]) for r in rows] == list(range(1, len(rows) + 1))


@pytest.mark.parametrize("name", ALGOS)
def test_state_round_trip(name):
    """A seed's state through a checkpoint file into a new algorithm: the same policy, and
    (optimiser moments, delay counters) the same next update."""
    env = make_env(make_cfg().env, seed=0)
    torch.manual_seed(0)
    algo = build_algo(name, env, hidden_sizes=(32, 32))
    batch = fixed_batch(env, 17)
    for _ in range(3):
        update_once(algo, batch.clone())
    buf = io.BytesIO()
    torch.save(algo.seed_state(0), buf)  # as a checkpoint stores it
    buf.seek(0)
    torch.manual_seed(1)  # different initial weights, all overwritten by the load
    copy = build_algo(name, env, hidden_sizes=(32, 32))
    copy.load_seed_state(0, torch.load(buf, weights_only=False))
    td = env.reset()
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        torch.testing.assert_close(
            copy.policy(0)(td.clone())["action"], algo.policy(0)(td.clone())["action"]
        )
    outs = []
    for agent in (algo, copy):
        torch.manual_seed(7)
        outs.append(update_once(agent, batch.clone()))
    torch.testing.assert_close(outs[0].to_dict(), outs[1].to_dict())
