"""Each impossible value stops the run before any work, naming the key and the value."""

from __future__ import annotations

import pytest
import torch

from sacrl.errors import ConfigError
from sacrl.run import train
from sacrl.schema import validate
from tests.conftest import make_cfg

BAD = [
    ("algo.lr=0", "algo.lr=0"),
    ("algo.lr=-1e-3", "algo.lr=-0.001"),
    ("algo.critic_lr=-1", "algo.critic_lr=-1"),
    ("algo.gamma=0", "algo.gamma=0"),
    ("algo.gamma=1.5", "algo.gamma=1.5"),
    (
        "offpolicy.batch_size=2000",
        "offpolicy.batch_size=2000",
    ),  # buffer_size is 1000 in the tiny config
    ("total_frames=-5", "total_frames=-5"),
    ("offpolicy.init_random_frames=-1", "offpolicy.init_random_frames=-1"),
    ("eval.every=-10", "eval.every=-10"),
    ("offpolicy.init_random_frames=5000", "offpolicy.init_random_frames=5000"),  # budget is 300
    ("runtime.device=tpu", "device='tpu'"),
    ("eval.video_size=[0,240]", "eval.video_size=[0, 240]"),
]


@pytest.mark.parametrize("override,named", BAD)
def test_bad_value_is_named(override, named):
    with pytest.raises(ConfigError) as err:
        validate(make_cfg(override))
    assert named in str(err.value)


@pytest.mark.skipif(torch.cuda.device_count() > 7, reason="this machine has a cuda:7")
def test_a_device_this_machine_lacks_is_named_before_any_work(tmp_path):
    with pytest.raises(ConfigError, match=r"^runtime.device='cuda:7' is invalid: "):
        train(make_cfg("runtime.device=cuda:7"), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_bad_value_stops_before_any_work(tmp_path):
    with pytest.raises(ConfigError):
        train(make_cfg("algo.lr=-1"), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_defaults_are_valid():
    validate(make_cfg(tiny=False))


@pytest.mark.parametrize(
    "algo,override,named",
    [
        ("td3", "algo.policy_delay=0", "algo.policy_delay=0"),
        ("td3", "algo.max_val=1.5", "algo.max_val=1.5"),
        ("td3", "algo.noise_clip=-0.1", "algo.noise_clip=-0.1"),
        ("sac_v", "algo.reward_scale=0", "algo.reward_scale=0"),
    ],
)
def test_bad_algo_value_is_named(algo, override, named):
    with pytest.raises(ConfigError) as err:
        validate(make_cfg(f"algo={algo}", override))
    assert named in str(err.value)


def test_an_eval_period_past_the_budget_is_refused():
    """eval_every > total_frames (> 0) evaluates never; the message names the budget."""
    with pytest.raises(ConfigError) as err:
        validate(make_cfg("eval.every=500"))  # the tiny budget is 300 frames
    assert "eval.every=500" in str(err.value) and "total_frames=300" in str(err.value)
    validate(make_cfg("eval.every=0"))  # never evaluating stays allowed
    validate(make_cfg("eval.every=300"))  # one evaluation, at the last frame


ES = ["algo=es", "algo.population=6", "algo.workers=1", "env.max_episode_steps=50"]


def test_an_es_eval_period_past_the_budget_is_refused():
    """ES reads eval.every too (in frames): past the budget it would never evaluate."""
    with pytest.raises(ConfigError) as err:
        validate(make_cfg(*ES, "total_frames=900", "eval.every=1000"))
    assert str(err.value).startswith("eval.every=1000 is invalid: longer than the budget")
    validate(make_cfg(*ES, "total_frames=900", "eval.every=900"))
    validate(make_cfg(*ES, "total_frames=900", "eval.every=0"))


def test_the_stairs_es_preset_runs_100_generations_and_evaluates_every_10_or_fewer():
    """Report 004's ES at its preset budget: 100+ generations even if every episode runs the
    full 1000 steps, and an evaluation at least every 10 generations of that length."""
    cfg = make_cfg("+experiment=stairs_es", tiny=False)
    validate(cfg)
    frames_per_generation = cfg.algo.population * 1000  # the stairs env's time limit
    assert cfg.total_frames // frames_per_generation >= 100
    assert 0 < cfg.eval.every <= 10 * frames_per_generation


def test_an_es_budget_below_one_generation_is_refused_saying_what_one_takes(tmp_path):
    """6 members x 50 steps: a generation takes up to 300 frames; 1000 frames of ES at
    population 256 on Ant ran 239,614 frames once, and never evaluated."""
    with pytest.raises(ConfigError) as err:
        train(make_cfg(*ES, "total_frames=200", "eval.every=0"), tmp_path / "r")
    message = str(err.value)
    assert message.startswith("total_frames=200 is invalid: smaller than one generation")
    assert "300 frames" in message
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("steps", [0, -1, 2.5])
def test_an_episode_limit_that_never_ends_an_episode_is_refused(steps, tmp_path):
    """env.max_episode_steps=-1 was accepted and the first evaluation never returned."""
    with pytest.raises(ConfigError, match=rf"^env.max_episode_steps={steps} is invalid"):
        train(make_cfg(f"env.max_episode_steps={steps}"), tmp_path / "r")
