"""The native SAC-V (algo=sac_v) against the 2018 paper's equations, computed here
independently, and against the TorchRL LossModule (algo=torchrl_sac_v) step by step."""

from __future__ import annotations

import pytest
import torch

from sacrl.algos.base import unpack
from sacrl.algos.stack import Member
from sacrl.envs import make_env
from tests.algos.reference import (
    agree_step_by_step,
    assert_sac_v_update_is_the_paper,
    fixed_batch,
)
from tests.conftest import make_cfg
from tests.helpers import build_algo, update_once

GAMMA, TAU, ALPHA, REWARD_SCALE = 0.9, 0.05, 0.3, 2.5
KW = dict(hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make_algo(env, **kwargs):
    torch.manual_seed(0)
    kw = dict(alpha=ALPHA, reward_scale=REWARD_SCALE)
    return build_algo("sac_v", env, **KW, **{**kw, **kwargs})


def native_nets(algo) -> dict:
    return {
        "actor": Member(algo.actor, 0),
        "q": lambda i, obs, act: Member(algo.q, i)(torch.cat([obs, act], -1)).squeeze(-1),
        "v": lambda obs: Member(algo.v, 0)(obs).squeeze(-1),
        "v_target": lambda obs: Member(algo.v_target, 0)(obs).squeeze(-1),
    }


def torchrl_nets(algo) -> dict:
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
    return nets


@pytest.mark.parametrize("n", [17, 1])
@pytest.mark.parametrize("actor_q", ["min", "q1"])
@pytest.mark.parametrize("name", ["sac_v", "torchrl_sac_v"])
def test_losses_match_paper_equations(env, n, actor_q, name):
    if name == "sac_v":
        algo, nets = make_algo(env, actor_q=actor_q), native_nets
    else:
        algo, nets = make_torchrl(env, actor_q=actor_q), torchrl_nets
    settings = dict(alpha=ALPHA, reward_scale=REWARD_SCALE, gamma=GAMMA)
    assert_sac_v_update_is_the_paper(algo, nets(algo), fixed_batch(env, n), actor_q, **settings)


def test_each_loss_reaches_only_its_own_network(env):
    algo = make_algo(env)
    nets = {"loss_actor": algo.actor, "loss_qvalue": algo.q, "loss_value": algo.v}
    tensors = [t.unsqueeze(0) for t in unpack(fixed_batch(env), "cpu")]
    out = algo.losses(*tensors, algo.draw_noise(1, 17))
    for key in nets:
        for net in nets.values():
            net.flat.data.grad.zero_()
        out[key].sum().backward(retain_graph=True)
        for other, net in nets.items():
            assert bool(net.flat.data.grad.abs().sum() > 0) == (other == key), (key, other)


def test_update_moves_only_target_v_by_tau(env):
    algo = make_algo(env)
    v0, target0 = algo.v.flat.data.clone(), algo.v_target.flat.data.clone()
    update_once(algo, fixed_batch(env))
    v1 = algo.v.flat.data
    assert not torch.allclose(v1, v0)
    torch.testing.assert_close(algo.v_target.flat.data, (1 - TAU) * target0 + TAU * v1)
    assert set(algo.state_parts) == {"actor", "q", "v", "v_target"}  # V's is the only target


def test_rejects_unknown_actor_q(env):
    with pytest.raises(ValueError, match="actor_q"):
        make_algo(env, actor_q="mean")


def make_torchrl(env, actor_q: str = "min"):
    torch.manual_seed(0)
    over = [f"loss.alpha={ALPHA}", f"loss.reward_scale={REWARD_SCALE}", f"loss.actor_q={actor_q}"]
    return build_algo("torchrl_sac_v", env, *over, **KW)


def copy_into_torchrl(native, ref) -> None:
    """Give the TorchRL-side SAC-V the native one's weights (actor, twin Q, V, target V)."""
    lone = native.seed_state(0)
    ref.policy(0).module[0].module.load_state_dict(lone["actor"])
    loss = ref.loss
    for i in range(2):
        for j, (w, b) in enumerate(native.q.layers):
            layer = loss.qvalue_network_params[i]["module", "net", str(2 * j)]
            layer["weight"].data.copy_(w[i])
            layer["bias"].data.copy_(b[i, 0])
    for params, key in ((loss.value_network_params, "v"),
                        (loss.target_value_network_params, "v_target")):  # fmt: skip
        for name, p in lone[key].items():
            layer, kind = name.split(".")
            params["module", layer, kind].data.copy_(p)


def test_agrees_with_the_torchrl_loss_step_by_step(env):
    native, ref = make_algo(env), make_torchrl(env)
    copy_into_torchrl(native, ref)
    agree_step_by_step(native, ref, env, 4, ("loss_actor", "loss_qvalue", "loss_value", "entropy"))
