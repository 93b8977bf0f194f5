"""One SAC update against the 2018b paper's equations, computed here independently."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from sacrl.algos.sac import SAC
from sacrl.envs import make_env
from tests.conftest import make_cfg

GAMMA, TAU = 0.9, 0.05


@pytest.fixture
def env():
    return make_env(make_cfg().env, seed=0)


def fixed_batch(env, n: int = 17) -> TensorDict:
    g = torch.Generator().manual_seed(1)
    o, a = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    return TensorDict(
        {
            "observation": torch.randn(n, o, generator=g),
            "action": torch.rand(n, a, generator=g) * 2 - 1,
            "next": {
                "observation": torch.randn(n, o, generator=g),
                "reward": torch.randn(n, 1, generator=g),
                "terminated": torch.rand(n, 1, generator=g) < 0.3,
                "done": torch.zeros(n, 1, dtype=torch.bool),
                "truncated": torch.zeros(n, 1, dtype=torch.bool),
            },
        },
        batch_size=[n],
    )


def squashed_sample(actor_net, obs, eps):
    """a = tanh(mu + sigma * eps) and log pi(a|s) with the tanh change of variables."""
    loc, log_std = actor_net(obs).chunk(2, -1)
    std = log_std.clamp(-20, 2).exp()
    u = loc + std * eps
    gauss = -0.5 * eps.pow(2) - std.log() - 0.5 * math.log(2 * math.pi)
    log_det = 2 * (math.log(2) - u - torch.nn.functional.softplus(-2 * u))
    return torch.tanh(u), (gauss - log_det).sum(-1)


def expected_losses(algo: SAC, batch: TensorDict, seed: int) -> dict[str, torch.Tensor]:
    actor_net = algo.policy.module[0].module[0]  # the MLP under the Gaussian head
    loss = algo.loss
    qs = [loss.qvalue_network_params[i] for i in range(2)]
    tqs = [loss.target_qvalue_network_params[i] for i in range(2)]

    def q(params, obs, act):
        with params.to_module(loss.qvalue_network):
            return loss.qvalue_network.module.net(torch.cat([obs, act], -1)).squeeze(-1)

    alpha = loss.log_alpha.exp().detach()
    n, a_dim = batch.shape[0], batch["action"].shape[-1]
    torch.manual_seed(seed)  # SACLoss draws next actions first, then current ones
    eps_next, eps_now = torch.randn(n, a_dim), torch.randn(n, a_dim)
    with torch.no_grad():
        nobs = batch["next", "observation"]
        a2, logp2 = squashed_sample(actor_net, nobs, eps_next)
        v_next = torch.min(q(tqs[0], nobs, a2), q(tqs[1], nobs, a2)) - alpha * logp2
        not_done = 1 - batch["next", "terminated"].float().squeeze(-1)
        y = batch["next", "reward"].squeeze(-1) + GAMMA * not_done * v_next
    obs, act = batch["observation"], batch["action"]
    # J_Q for each network on the full batch (TorchRL sums the two, without the 1/2).
    loss_q = sum(((q(p, obs, act) - y) ** 2).mean() for p in qs)
    a1, logp1 = squashed_sample(actor_net, obs, eps_now)
    q_pi = torch.min(q(qs[0], obs, a1), q(qs[1], obs, a1))
    return {
        "loss_qvalue": loss_q,
        "loss_actor": (alpha * logp1 - q_pi).mean(),  # J_pi
        "loss_alpha": (-loss.log_alpha * (logp1.detach() + loss.target_entropy)).mean(),
    }


def test_update_matches_paper_equations(env):
    torch.manual_seed(0)
    algo = SAC(env, hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)
    batch = fixed_batch(env)
    want = expected_losses(algo, batch, seed=123)
    torch.manual_seed(123)
    got = algo.update(batch.clone())
    for key, value in want.items():
        torch.testing.assert_close(got[key], value.detach(), rtol=1e-4, atol=1e-5)
    assert algo.loss.target_entropy == -env.action_spec.shape[-1]


def test_update_moves_parameters_and_targets_by_tau(env):
    torch.manual_seed(0)
    algo = SAC(env, hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)
    loss = algo.loss
    actor0 = loss.actor_network_params.clone()
    q0 = loss.qvalue_network_params.clone()
    target0 = loss.target_qvalue_network_params.clone()
    alpha0 = loss.log_alpha.detach().clone()
    algo.update(fixed_batch(env))
    q1 = loss.qvalue_network_params
    for name, val in [("actor", actor0), ("q", q0)]:
        now = loss.actor_network_params if name == "actor" else q1
        assert not torch.allclose(
            torch.cat([v.flatten() for v in now.values(True, True)]),
            torch.cat([v.flatten() for v in val.values(True, True)]),
        )
    assert loss.log_alpha.item() != alpha0.item()
    # Polyak: target <- (1 - tau) target + tau * online (the online weights after the step)
    want = target0.apply(lambda t, o: (1 - TAU) * t + TAU * o, q1.detach())
    torch.testing.assert_close(loss.target_qvalue_network_params.to_dict(), want.to_dict())


def test_fixed_temperature_keeps_alpha(env):
    algo = SAC(env, hidden_sizes=(32, 32), learn_alpha=False, alpha_init=0.1)
    out = algo.update(fixed_batch(env))
    assert out["alpha"].item() == pytest.approx(0.1)
    algo.update(fixed_batch(env))
    assert algo.loss.log_alpha.exp().item() == pytest.approx(0.1)
