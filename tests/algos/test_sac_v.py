"""The native SAC-V (algo=sac_v) against the 2018 paper's equations, computed here
independently, and against the TorchRL LossModule (algo=torchrl_sac_v) step by step."""

from __future__ import annotations

import pytest
import torch

from sacrl.algos.base import unpack
from sacrl.algos.stack import Member
from sacrl.envs import make_env
from tests.algos.reference import fixed_batch, sac_v_paper_losses
from tests.conftest import make_cfg
from tests.helpers import assert_close_rounded, build_algo, update_once

GAMMA, TAU, ALPHA, REWARD_SCALE = 0.9, 0.05, 0.3, 2.5
KW = dict(hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make_algo(env, **kwargs):
    torch.manual_seed(0)
    kw = dict(alpha=ALPHA, reward_scale=REWARD_SCALE)
    return build_algo("sac_v", env, **KW, **{**kw, **kwargs})


def expected_losses(algo, batch, seed, actor_q):
    nets = {
        "actor": Member(algo.actor, 0),
        "q": lambda i, obs, act: Member(algo.q, i)(torch.cat([obs, act], -1)).squeeze(-1),
        "v": lambda obs: Member(algo.v, 0)(obs).squeeze(-1),
        "v_target": lambda obs: Member(algo.v_target, 0)(obs).squeeze(-1),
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
    native = make_algo(env)
    over = [f"loss.alpha={ALPHA}", f"loss.reward_scale={REWARD_SCALE}"]
    ref = build_algo("torchrl_sac_v", env, *over, **KW)
    copy_into_torchrl(native, ref)
    for step in range(4):
        batch = fixed_batch(env, 17)
        torch.manual_seed(step)
        a = update_once(native, batch.clone())
        torch.manual_seed(step)
        b = update_once(ref, batch.clone())
        for key in ("loss_actor", "loss_qvalue", "loss_value", "entropy"):
            assert_close_rounded(a[key], b[key], steps=step + 1, terms=17, msg=key)
