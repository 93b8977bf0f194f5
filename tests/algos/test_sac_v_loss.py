"""SAC-V's TorchRL LossModule (sac_v_loss.py, algo=torchrl_sac_v through the adapter): each
loss reaches only its own network, only V has a target; its losses against the paper's
equations are tested beside the native SAC-V's (test_sac_v.py)."""

from __future__ import annotations

import pytest
import torch

from sacrl.envs import make_env
from tests.algos.reference import fixed_batch
from tests.conftest import make_cfg
from tests.helpers import build_algo, update_once

GAMMA, TAU, ALPHA, REWARD_SCALE = 0.9, 0.05, 0.3, 2.5


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make_algo(env, actor_q: str = "min"):
    torch.manual_seed(0)
    over = [f"loss.alpha={ALPHA}", f"loss.reward_scale={REWARD_SCALE}", f"loss.actor_q={actor_q}"]
    return build_algo("torchrl_sac_v", env, *over, hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)


def _grads(params) -> list[torch.Tensor | None]:
    return [p.grad for p in params.values(True, True)]


def test_each_loss_reaches_only_its_own_network(env):
    algo = make_algo(env)
    loss = algo.loss
    groups = {
        "loss_actor": loss.actor_network_params,
        "loss_qvalue": loss.qvalue_network_params,
        "loss_value": loss.value_network_params,
    }
    out = loss(fixed_batch(env))
    for key in groups:
        for params in groups.values():
            for p in params.values(True, True):
                p.grad = None
        out[key].backward(retain_graph=True)
        for other_key, params in groups.items():
            touched = [g is not None and bool(g.abs().sum() > 0) for g in _grads(params)]
            assert any(touched) if other_key == key else not any(touched), (key, other_key)
    assert not any(p.requires_grad for p in loss.target_value_network_params.values(True, True))


def test_only_v_has_a_target_network(env):
    algo = make_algo(env)
    targets = [name for name, _ in algo.loss.named_children() if name.startswith("target_")]
    assert targets == ["target_value_network_params"]
    assert algo.target_update._target_names == ["target_value_network_params"]
    assert not [k for k in algo.loss.state_dict() if k.startswith(("target_actor", "target_q"))]


def test_update_moves_target_v_by_tau(env):
    algo = make_algo(env)
    loss = algo.loss
    v0 = loss.value_network_params.clone()
    target0 = loss.target_value_network_params.clone()
    update_once(algo, fixed_batch(env))
    v1 = loss.value_network_params.detach()
    assert not torch.allclose(v1["module", "0", "weight"], v0["module", "0", "weight"])
    # Polyak: target <- (1 - tau) target + tau * V (the weights after the step)
    want = target0.apply(lambda t, o: (1 - TAU) * t + TAU * o, v1)
    torch.testing.assert_close(loss.target_value_network_params.to_dict(), want.to_dict())


def test_rejects_unknown_actor_q(env):
    with pytest.raises(ValueError, match="actor_q"):
        make_algo(env, actor_q="mean")
