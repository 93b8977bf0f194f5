"""Every config in conf/ composes, and every algo/env pair instantiates."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from sacrl.algos import SeedView
from sacrl.app import config_dir
from sacrl.envs import make_env
from sacrl.errors import ConfigError
from sacrl.resuming import read_config
from sacrl.schema import validate
from tests.conftest import make_cfg
from tests.helpers import ALGOS, ENVS, LOGGERS, OPTIONAL_ENVS, config_choices

CONF = Path(config_dir())


def test_every_group_has_choices():
    assert "sac" in ALGOS and {"reacher", "ant"} <= set(ENVS)
    assert {"tensorboard", "wandb", "none"} <= set(LOGGERS)


def test_the_logger_group_says_where_metrics_go_beside_metrics_csv():
    """metrics.csv is always written: the default logger adds nothing, and there is no
    logger=csv (the command line's check says so, test_cli)."""
    assert "csv" not in LOGGERS and dict(make_cfg().logger) == {"none": {}}


def test_an_old_run_folders_csv_logger_still_validates():
    """Run folders written while logger=csv was the default hold ``logger: {csv: {}}`` (the
    studies' folders; some of them are older still, with keys that moved since)."""
    cfg = make_cfg()
    cfg.logger = {"csv": {}}
    validate(cfg)
    old = sorted((Path(__file__).parents[1] / "studies").glob("*/runs/*/config.yaml"))
    old = [p for p in old if "csv" in OmegaConf.load(p).logger]
    passed = 0
    for path in old:
        try:
            validate(read_config(path))  # as sacrl reads a run folder's config
            passed += 1
        except ConfigError as err:
            assert "logger" not in str(err), path
    assert passed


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
    cfg = make_cfg("logger=[tensorboard,wandb]")
    assert set(cfg.logger) == {"tensorboard", "wandb"}


@pytest.mark.parametrize("experiment", config_choices("experiment"))
def test_experiment_composes_and_validates(experiment):
    cfg = make_cfg(f"+experiment={experiment}", tiny=False)
    validate(cfg)  # e.g. an evaluation schedule that evaluates within the budget
    assert cfg.total_frames > 0


def test_stairs_sac_v_is_report_004s_sac():
    """Report 004's SAC has a value network (its Algorithm 1 and the code it names): algo
    sac_v with Table I's settings, on the env and evaluation of the ES preset."""
    cfg = make_cfg("+experiment=stairs_sac_v", tiny=False)
    es = make_cfg("+experiment=stairs_es", tiny=False)
    assert cfg.algo._target_ == "sacrl.algos.sac_v.SACV" and cfg.env == es.env
    o = cfg.offpolicy
    assert (o.batch_size, o.buffer_size, cfg.total_frames, cfg.seed) == (
        128,
        1_000_000,
        1_000_000,
        42,
    )
    a = cfg.algo
    assert (a.lr, a.hidden_sizes, a.gamma, a.tau) == (3e-4, [256, 256], 0.99, 0.01)
    assert (a.alpha, a.reward_scale) == (1.0, 1.0)  # the named code's value target: Q - log pi
    assert cfg.eval.episodes == es.eval.episodes
