"""The fused SAC-V (the default impl) against the 2018 paper's equations, computed here
independently, and against the TorchRL-based SACVLoss step by step."""

from __future__ import annotations

import pytest
import torch

from sacrl.algos.sac_v import SACV
from sacrl.algos.sac_v_fused import FusedSACV
from sacrl.envs import make_env
from tests.algos.reference import fixed_batch, sac_v_paper_losses
from tests.conftest import make_cfg
from tests.helpers import assert_close_rounded

GAMMA, TAU, ALPHA, REWARD_SCALE = 0.9, 0.05, 0.3, 2.5
KW = dict(hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU, alpha=ALPHA, reward_scale=REWARD_SCALE)


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make_algo(env, **kwargs) -> FusedSACV:
    torch.manual_seed(0)
    return FusedSACV(env, **{**KW, **kwargs})


def q_net(algo, i, x):
    """Q_i written out as a plain ReLU MLP from the stacked weights ([n, out, in])."""
    layers = algo.q.layers()
    for j, (w, b) in enumerate(layers):
        x = x @ w[i].T + b[i, 0]
        if j < len(layers) - 1:
            x = torch.relu(x)
    return x.squeeze(-1)


def expected_losses(algo, batch, seed, actor_q):
    nets = {
        "actor": algo.actor_net[0],
        "q": lambda i, obs, act: q_net(algo, i, torch.cat([obs, act], -1)),
        "v": lambda obs: algo.v(obs).squeeze(-1),
        "v_target": lambda obs: algo.v_target(obs).squeeze(-1),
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
    got = algo.update(batch.clone())
    for key, value in want.items():
        assert_close_rounded(got[key], value, terms=17, msg=key)
    assert got["alpha"].item() == pytest.approx(ALPHA)


def test_each_loss_reaches_only_its_own_network(env):
    algo = make_algo(env)
    nets = {"loss_actor": algo.flat_actor, "loss_qvalue": algo.flat_q, "loss_value": algo.flat_v}
    batch = fixed_batch(env)
    from sacrl.algos.sac_fused import unpack

    out = algo.losses(*unpack(batch, "cpu"))
    for key in nets:
        for flat in nets.values():
            flat.grad.zero_()
        out[key].backward(retain_graph=True)
        for other, flat in nets.items():
            assert bool(flat.grad.abs().sum() > 0) == (other == key), (key, other)


def test_update_moves_only_target_v_by_tau(env):
    algo = make_algo(env)
    v0, target0 = algo.flat_v.clone(), algo.flat_v_target.clone()
    algo.update(fixed_batch(env))
    assert not torch.allclose(algo.flat_v, v0)
    torch.testing.assert_close(algo.flat_v_target, (1 - TAU) * target0 + TAU * algo.flat_v)
    assert not hasattr(algo, "q_target") and not hasattr(algo, "actor_target")


def test_agrees_with_the_torchrl_loss_step_by_step(env):
    torch.manual_seed(0)
    fused = FusedSACV(env, **KW)
    ref = SACV(env, **KW)
    ref.policy.module[0].module.load_state_dict(fused.actor_net.state_dict())
    loss = ref.loss
    for i in range(2):
        for j, (w, b) in enumerate(fused.q.layers()):
            layer = loss.qvalue_network_params[i]["module", "net", str(2 * j)]
            layer["weight"].data.copy_(w[i])
            layer["bias"].data.copy_(b[i, 0])
    pairs = (
        (loss.value_network_params, fused.v),
        (loss.target_value_network_params, fused.v_target),
    )
    for params, mlp in pairs:
        for name, p in mlp.named_parameters():
            layer, kind = name.split(".")
            params["module", layer, kind].data.copy_(p)
    for step in range(4):
        batch = fixed_batch(env, 17)
        torch.manual_seed(step)
        a = fused.update(batch.clone())
        torch.manual_seed(step)
        b = ref.update(batch.clone())
        for key in ("loss_actor", "loss_qvalue", "loss_value", "entropy"):
            assert_close_rounded(a[key], b[key], steps=step + 1, terms=17, msg=key)
