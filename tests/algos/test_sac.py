"""One SAC update against the 2018b paper's equations, computed here independently."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from sacrl.algos.sac import make_sac
from sacrl.algos.sac_fused import FusedSAC
from sacrl.envs import make_env
from tests.algos.reference import fixed_batch, squashed_sample
from tests.conftest import make_cfg
from tests.helpers import assert_close_rounded

GAMMA, TAU = 0.9, 0.05


@pytest.fixture
def env():
    return make_env(make_cfg().env, seed=0)


class Nets:
    """The networks of either implementation, as plain functions of tensors."""

    def __init__(self, algo):
        self.algo = algo
        if isinstance(algo, FusedSAC):
            self.actor_mlp = algo.actor_net[0]
            self.log_alpha, self.target_entropy = algo.log_alpha, algo.target_entropy
        else:
            self.actor_mlp = algo.policy.module[0].module[0]
            self.log_alpha, self.target_entropy = algo.loss.log_alpha, algo.loss.target_entropy

    def q(self, i: int, obs, act, target: bool = False):
        x = torch.cat([obs, act], -1)
        if isinstance(self.algo, FusedSAC):
            return (self.algo.q_target if target else self.algo.q)(x)[i].squeeze(-1)
        loss = self.algo.loss
        params = loss.target_qvalue_network_params if target else loss.qvalue_network_params
        with params[i].to_module(loss.qvalue_network):
            return loss.qvalue_network.module.net(x).squeeze(-1)

    def q_params(self, target: bool = False) -> torch.Tensor:
        if isinstance(self.algo, FusedSAC):
            net = self.algo.q_target if target else self.algo.q
            return torch.cat([p.detach().flatten() for p in net.parameters()])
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


IMPLS = ["fused", "torchrl"]


@pytest.mark.parametrize("impl", IMPLS)
def test_update_matches_paper_equations(env, impl):
    torch.manual_seed(0)
    algo = make_sac(env, impl=impl, hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)
    nets = Nets(algo)
    batch = fixed_batch(env)
    want = expected_losses(nets, batch, seed=123)
    torch.manual_seed(123)
    got = algo.update(batch.clone())
    for key, value in want.items():
        assert_close_rounded(got[key], value.detach(), terms=17)
    assert nets.target_entropy == -env.action_spec.shape[-1]


@pytest.mark.parametrize("impl", IMPLS)
def test_update_moves_parameters_and_targets_by_tau(env, impl):
    torch.manual_seed(0)
    algo = make_sac(env, impl=impl, hidden_sizes=(32, 32), gamma=GAMMA, tau=TAU)
    nets = Nets(algo)
    actor0 = torch.cat([p.detach().flatten().clone() for p in nets.actor_mlp.parameters()])
    q0, target0 = nets.q_params().clone(), nets.q_params(target=True).clone()
    assert torch.equal(q0, target0)
    alpha0 = nets.log_alpha.item()
    algo.update(fixed_batch(env))
    actor1 = torch.cat([p.detach().flatten() for p in nets.actor_mlp.parameters()])
    q1 = nets.q_params()
    assert not torch.allclose(actor1, actor0) and not torch.allclose(q1, q0)
    assert nets.log_alpha.item() != alpha0
    # Polyak: target <- (1 - tau) target + tau * online (the online weights after the step)
    torch.testing.assert_close(nets.q_params(target=True), (1 - TAU) * target0 + TAU * q1)


@pytest.mark.parametrize("impl", IMPLS)
def test_fixed_temperature_keeps_alpha(env, impl):
    algo = make_sac(env, impl=impl, hidden_sizes=(32, 32), learn_alpha=False, alpha_init=0.1)
    out = algo.update(fixed_batch(env))
    assert out["alpha"].item() == pytest.approx(0.1)
    algo.update(fixed_batch(env))
    assert Nets(algo).log_alpha.exp().item() == pytest.approx(0.1)


def test_implementations_agree_step_by_step(env):
    """Same initial weights and noise: fused and TorchRL give the same losses for 5 steps."""
    torch.manual_seed(0)
    fused = make_sac(env, impl="fused", hidden_sizes=(32, 32))
    ref = make_sac(env, impl="torchrl", hidden_sizes=(32, 32))
    ref.policy.module[0].module.load_state_dict(fused.actor_net.state_dict())
    for i in range(2):
        for j, (w, b) in enumerate(fused.q.layers()):
            for params in (ref.loss.qvalue_network_params, ref.loss.target_qvalue_network_params):
                layer = params[i]["module", "net", str(2 * j)]
                layer["weight"].data.copy_(w[i])
                layer["bias"].data.copy_(b[i, 0])
    for step in range(5):
        batch = fixed_batch(env)
        torch.manual_seed(step)
        a = fused.update(batch.clone())
        torch.manual_seed(step)
        b = ref.update(batch.clone())
        for key in ("loss_qvalue", "loss_actor", "loss_alpha", "alpha"):
            assert_close_rounded(a[key], b[key], steps=step + 1, terms=17)


def test_acting_policy_samples_the_squashed_gaussian(env):
    """The collector's policy: tanh(mu + sigma eps) when exploring, tanh(mu) in evaluation."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    algo = make_sac(env, impl="fused", hidden_sizes=(32, 32))
    td = env.reset()
    loc, scale = algo.actor_net(td["observation"])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        torch.testing.assert_close(algo.policy(td.clone())["action"], torch.tanh(loc))
    torch.manual_seed(5)
    eps = torch.randn_like(loc)
    torch.manual_seed(5)
    with set_exploration_type(ExplorationType.RANDOM):
        action = algo.policy(td.clone())["action"]
    torch.testing.assert_close(action, torch.tanh(loc + scale * eps))
    assert not torch.allclose(action, torch.tanh(loc))


def test_bf16_update_stays_close_to_fp32_and_keeps_fp32_state():
    """precision=bf16: the same losses and gradients as fp32 up to bf16 rounding of the
    hidden layers (a few per mille); parameters, gradients and Adam moments stay fp32."""
    env = make_env(make_cfg().env, seed=0)
    torch.manual_seed(0)
    fp32 = FusedSAC(env, hidden_sizes=(64, 64))
    torch.manual_seed(0)
    bf16 = FusedSAC(env, hidden_sizes=(64, 64), precision="bf16")
    batch = fixed_batch(env, 64)
    torch.manual_seed(1)
    a = fp32.update(batch)
    torch.manual_seed(1)
    b = bf16.update(batch)
    for key in ("loss_qvalue", "loss_actor"):
        assert b[key].dtype == torch.float32
        assert b[key].item() == pytest.approx(a[key].item(), rel=1e-2)
    assert b["loss_qvalue"].item() != a["loss_qvalue"].item()  # bf16 did run
    for mine, theirs in ((bf16.flat_q, fp32.flat_q), (bf16.flat_actor, fp32.flat_actor)):
        assert mine.dtype == mine.grad.dtype == torch.float32
        error = (mine.grad - theirs.grad).norm() / theirs.grad.norm()
        assert 0 < error < 0.05
    assert bf16.optimizer.state[bf16.flat_q]["exp_avg"].dtype == torch.float32
