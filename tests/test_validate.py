"""Each impossible value stops the run before any work, naming the key and the value."""

from __future__ import annotations

import pytest

from sacrl.errors import ConfigError
from sacrl.run import train
from sacrl.validate import validate
from tests.conftest import make_cfg

BAD = [
    ("algo.lr=0", "algo.lr=0"),
    ("algo.lr=-1e-3", "algo.lr=-0.001"),
    ("algo.critic_lr=-1", "algo.critic_lr=-1"),
    ("algo.gamma=0", "algo.gamma=0"),
    ("algo.gamma=1.5", "algo.gamma=1.5"),
    ("batch_size=2000", "batch_size=2000"),  # buffer_size is 1000 in the tiny config
    ("total_frames=-5", "total_frames=-5"),
    ("init_random_frames=-1", "init_random_frames=-1"),
    ("eval_every=-10", "eval_every=-10"),
    ("init_random_frames=5000", "init_random_frames=5000"),  # budget is 300
    ("device=tpu", "device='tpu'"),
    ("device=cuda:7", "device='cuda:7'"),
    ("video_size=[0,240]", "video_size=[0, 240]"),
]


@pytest.mark.parametrize("override,named", BAD)
def test_bad_value_is_named(override, named):
    with pytest.raises(ConfigError) as err:
        validate(make_cfg(override))
    assert named in str(err.value)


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
        ("sac", "algo.precision=fp16", "algo.precision='fp16'"),
    ],
)
def test_bad_algo_value_is_named(algo, override, named):
    with pytest.raises(ConfigError) as err:
        validate(make_cfg(f"algo={algo}", override))
    assert named in str(err.value)
