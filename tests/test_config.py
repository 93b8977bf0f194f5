"""Every config in conf/ composes, and every algo/env pair instantiates."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from hydra.utils import instantiate

from sacrl.algos import SeedView
from sacrl.app import config_dir
from sacrl.envs import make_env
from tests.conftest import make_cfg

CONF = Path(config_dir())


def _choices(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF / group).glob("*.yaml"))


ALGOS, ENVS, LOGGERS = _choices("algo"), _choices("env"), _choices("logger")
OPTIONAL_ENVS = {"drake_reach": "pydrake"}


def test_every_group_has_choices():
    assert "sac" in ALGOS and {"reacher", "ant"} <= set(ENVS)
    assert {"csv", "tensorboard", "wandb", "none"} <= set(LOGGERS)


@pytest.mark.parametrize("algo,env", list(itertools.product(ALGOS, ENVS)))
def test_algo_env_composes_and_instantiates(algo, env):
    if env in OPTIONAL_ENVS:
        pytest.importorskip(OPTIONAL_ENVS[env])
    cfg = make_cfg(f"algo={algo}", f"env={env}")
    assert cfg.env.name == env
    train_env = make_env(cfg.env, seed=0)
    agent = instantiate(cfg.algo, _convert_="all")(train_env, device="cpu")
    if hasattr(agent, "seed_state"):  # an off-policy algorithm: seed 0 of K = 1
        agent = SeedView(agent)
    td = agent.policy(train_env.reset())
    assert td["action"].shape == train_env.action_spec.shape


@pytest.mark.parametrize("logger", LOGGERS)
def test_logger_composes(logger):
    assert logger in make_cfg(f"logger={logger}").logger


def test_several_loggers_at_once():
    cfg = make_cfg("logger=[csv,tensorboard,wandb]")
    assert set(cfg.logger) == {"csv", "tensorboard", "wandb"}


@pytest.mark.parametrize("experiment", _choices("experiment"))
def test_experiment_composes(experiment):
    assert make_cfg(f"+experiment={experiment}", tiny=False).total_frames > 0
