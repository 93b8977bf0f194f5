"""SAC-V's TorchRL LossModule (sac_v_loss.py, algo=torchrl_sac_v through the adapter): its
three losses against the 2018 paper's equations, computed here independently."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from sacrl.envs import make_env
from tests.algos.reference import fixed_batch, sac_v_paper_losses
from tests.conftest import make_cfg
from tests.helpers import assert_close_rounded, build_algo, update_once

GAMMA, TAU, ALPHA, REWARD_SCALE = 0.9, 0.05, 0.3, 2.5


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make_algo(env, actor_q: str = "min"):
    torch.manual_seed(0)
    over = [f"loss.alpha={ALPHA}", f"loss.reward_scale={REWARD_SCALE}", f"loss.actor_q={actor_q}"]
    return build_algo("torchrl_sac_v", env, *over, hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)


def expected_losses(algo, batch: TensorDict, seed: int, actor_q: str) -> dict:
    loss = algo.loss
    actor_net = algo.policy(0).module[0].module[0]  # the MLP under the Gaussian head

    def q(i, obs, act):
        with loss.qvalue_network_params[i].to_module(loss.qvalue_network):
            return loss.qvalue_network.module.net(torch.cat([obs, act], -1)).squeeze(-1)

    def v(params, obs):
        with params.to_module(loss.value_network):
            return loss.value_network.module(obs).squeeze(-1)

    nets = {
        "actor": actor_net,
        "q": q,
        "v": lambda obs: v(loss.value_network_params, obs),
        "v_target": lambda obs: v(loss.target_value_network_params, obs),
    }
    return sac_v_paper_losses(
        nets, batch, seed, actor_q, alpha=ALPHA, reward_scale=REWARD_SCALE, gamma=GAMMA
    )


@pytest.mark.parametrize("n", [17, 1])
@pytest.mark.parametrize("actor_q", ["min", "q1"])
def test_losses_match_paper_equations(env, n, actor_q):
    algo = make_algo(env, actor_q=actor_q)
    batch = fixed_batch(env, n)
    with torch.no_grad():
        want = expected_losses(algo, batch, seed=123, actor_q=actor_q)
    torch.manual_seed(123)
    got = update_once(algo, batch.clone())
    for key, value in want.items():
        assert_close_rounded(got[key], value, terms=17, msg=key)
    assert got["alpha"].item() == pytest.approx(ALPHA)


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
