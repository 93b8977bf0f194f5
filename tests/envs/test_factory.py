"""The env factory: TorchRL's spec check passes and seeding is reproducible."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from sacrl.envs import make_env
from tests.conftest import make_cfg


@pytest.mark.parametrize("env", ["reacher", "ant"])
def test_check_env_specs(env):
    check_env_specs(make_env(make_cfg(f"env={env}").env, seed=0))


def test_same_seed_same_rollout():
    cfg = make_cfg().env
    torch.manual_seed(0)
    a = make_env(cfg, seed=3).rollout(20)
    torch.manual_seed(0)
    b = make_env(cfg, seed=3).rollout(20)
    assert torch.equal(a["next", "observation"], b["next", "observation"])


def test_gym_env_reads_the_gymnasium_env_under_torchrls():
    """``envs.gym_env`` reads TorchRL's private ``GymEnv._env``: if TorchRL renames it, this
    fails here instead of the direct collector and the evaluation failing elsewhere."""
    import gymnasium as gym

    from sacrl.envs import gym_env

    env = make_env(make_cfg().env, seed=0)
    inner = gym_env(env)
    assert isinstance(inner, gym.Env)
    assert inner.spec.id == make_cfg().env.id
    obs, _ = inner.reset(seed=1)
    assert obs.shape == env.observation_spec["observation"].shape
