"""One SAC update against the 2018b paper's equations, computed here independently, for the
native SAC (algo=sac) and TorchRL's SACLoss through the adapter (algo=torchrl_sac)."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.algos.sac import SAC
from sacrl.algos.stack import Member
from sacrl.envs import make_env
from tests.algos.reference import agree_step_by_step, fixed_batch, squashed_sample
from tests.conftest import make_cfg
from tests.helpers import assert_close_rounded, build_algo, update_once

GAMMA, TAU = 0.9, 0.05
IMPLS = ["sac", "torchrl_sac"]


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make(env, name: str, **kwargs):
    torch.manual_seed(0)
    if name == "sac":
        return build_algo("sac", env, hidden_sizes=(32, 32), **kwargs)
    over = [f"loss.{k}={v}" for k, v in kwargs.items() if k not in ("gamma", "tau")]
    own = {k: v for k, v in kwargs.items() if k in ("gamma", "tau")}
    return build_algo("torchrl_sac", env, *over, hidden_sizes=(32, 32), **own)


class Nets:
    """The networks of either implementation, as plain functions of tensors."""

    def __init__(self, algo):
        self.algo = algo
        if isinstance(algo, SAC):
            self.actor_mlp = Member(algo.actor, 0)
            self.log_alpha, self.target_entropy = algo.log_alpha[0], algo.target_entropy
        else:
            self.actor_mlp = algo.policy(0).module[0].module[0]
            self.log_alpha, self.target_entropy = algo.loss.log_alpha, algo.loss.target_entropy

    def q(self, i: int, obs, act, target: bool = False):
        x = torch.cat([obs, act], -1)
        if isinstance(self.algo, SAC):
            return (self.algo.q_target if target else self.algo.q)(x[None])[0, i].squeeze(-1)
        loss = self.algo.loss
        params = loss.target_qvalue_network_params if target else loss.qvalue_network_params
        with params[i].to_module(loss.qvalue_network):
            return loss.qvalue_network.module.net(x).squeeze(-1)

    def actor_params(self) -> torch.Tensor:
        if isinstance(self.algo, SAC):
            return self.algo.actor.flat.data.clone()
        return torch.cat([p.detach().flatten() for p in self.actor_mlp.parameters()])

    def q_params(self, target: bool = False) -> torch.Tensor:
        if isinstance(self.algo, SAC):
            return (self.algo.q_target if target else self.algo.q).flat.data.clone()
        loss = self.algo.loss
        params = loss.target_qvalue_network_params if target else loss.qvalue_network_params
        return torch.cat([p.detach().flatten() for p in params.values(True, True)])


def expected_losses(nets: Nets, batch: TensorDict, seed: int) -> dict[str, torch.Tensor]:
    alpha = nets.log_alpha.exp().detach()
    n, a_dim = batch.shape[0], batch["action"].shape[-1]
    torch.manual_seed(seed)  # both draw next actions first, then current ones
    eps_next, eps_now = torch.randn(n, a_dim), torch.randn(n, a_dim)
    with torch.no_grad():
        nobs = batch["next", "observation"]
        a2, logp2 = squashed_sample(nets.actor_mlp, nobs, eps_next)
        q_next = torch.min(nets.q(0, nobs, a2, target=True), nets.q(1, nobs, a2, target=True))
        not_done = 1 - batch["next", "terminated"].float().squeeze(-1)
        y = batch["next", "reward"].squeeze(-1) + GAMMA * not_done * (q_next - alpha * logp2)
    obs, act = batch["observation"], batch["action"]
    # J_Q for each network on the full batch (the implementations sum both, without the 1/2).
    loss_q = sum(((nets.q(i, obs, act) - y) ** 2).mean() for i in range(2))
    a1, logp1 = squashed_sample(nets.actor_mlp, obs, eps_now)
    q_pi = torch.min(nets.q(0, obs, a1), nets.q(1, obs, a1))
    return {
        "loss_qvalue": loss_q,
        "loss_actor": (alpha * logp1 - q_pi).mean(),  # J_pi
        "loss_alpha": (-nets.log_alpha * (logp1.detach() + nets.target_entropy)).mean(),
    }


@pytest.mark.parametrize("name", IMPLS)
def test_update_matches_paper_equations(env, name):
    algo = make(env, name, gamma=GAMMA, tau=TAU)
    nets = Nets(algo)
    batch = fixed_batch(env)
    want = expected_losses(nets, batch, seed=123)
    torch.manual_seed(123)
    got = update_once(algo, batch.clone())
    for key, value in want.items():
        assert_close_rounded(got[key], value.detach(), terms=17)
    assert nets.target_entropy == -env.action_spec.shape[-1]


@pytest.mark.parametrize("name", IMPLS)
def test_update_moves_parameters_and_targets_by_tau(env, name):
    algo = make(env, name, gamma=GAMMA, tau=TAU)
    nets = Nets(algo)
    actor0 = nets.actor_params()
    q0, target0 = nets.q_params().clone(), nets.q_params(target=True).clone()
    assert torch.equal(q0, target0)
    alpha0 = nets.log_alpha.item()
    update_once(algo, fixed_batch(env))
    actor1 = nets.actor_params()
    q1 = nets.q_params()
    assert not torch.allclose(actor1, actor0) and not torch.allclose(q1, q0)
    assert nets.log_alpha.item() != alpha0
    # Polyak: target <- (1 - tau) target + tau * online (the online weights after the step)
    torch.testing.assert_close(nets.q_params(target=True), (1 - TAU) * target0 + TAU * q1)


FIXED = {"sac": dict(learn_alpha=False), "torchrl_sac": dict(fixed_alpha=True)}


@pytest.mark.parametrize("name", IMPLS)
def test_fixed_temperature_keeps_alpha(env, name):
    algo = make(env, name, alpha_init=0.1, **FIXED[name])
    out = update_once(algo, fixed_batch(env))
    assert out["alpha"].item() == pytest.approx(0.1)
    update_once(algo, fixed_batch(env))
    assert Nets(algo).log_alpha.exp().item() == pytest.approx(0.1)


def copy_into_torchrl(native: SAC, ref) -> None:
    """Give TorchRL's SACLoss the native SAC's weights (actor, twin Q and its targets)."""
    lone = native.seed_state(0)
    ref.policy(0).module[0].module.load_state_dict(lone["actor"])
    for i in range(2):
        for j, (w, b) in enumerate(native.q.layers):
            for params in (ref.loss.qvalue_network_params, ref.loss.target_qvalue_network_params):
                layer = params[i]["module", "net", str(2 * j)]
                layer["weight"].data.copy_(w[i])
                layer["bias"].data.copy_(b[i, 0])


def test_implementations_agree_step_by_step(env):
    """Same initial weights and noise: native and TorchRL give the same losses for 5 steps."""
    native, ref = make(env, "sac"), make(env, "torchrl_sac")
    copy_into_torchrl(native, ref)
    agree_step_by_step(native, ref, env, 5, ("loss_qvalue", "loss_actor", "loss_alpha", "alpha"))


def test_acting_policy_samples_the_squashed_gaussian(env):
    """The collector's policy: tanh(mu + sigma eps) when exploring, tanh(mu) in evaluation."""
    algo = make(env, "sac")
    policy, td = algo.policy(0), env.reset()
    loc, log_std = Member(algo.actor, 0)(td["observation"]).chunk(2, -1)
    scale = log_std.clamp(-20, 2).exp()
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        torch.testing.assert_close(policy(td.clone())["action"], torch.tanh(loc))
    torch.manual_seed(5)
    eps = torch.randn_like(loc)
    torch.manual_seed(5)
    with set_exploration_type(ExplorationType.RANDOM):
        action = policy(td.clone())["action"]
    torch.testing.assert_close(action, torch.tanh(loc + scale * eps))
    assert not torch.allclose(action, torch.tanh(loc))
