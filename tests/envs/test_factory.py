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
