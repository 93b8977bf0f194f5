"""TD3: delayed actor and target updates, clipped target smoothing, exploration noise."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.algos.td3 import TD3
from sacrl.algos.td3_fused import FusedTD3
from sacrl.envs import make_env
from tests.algos.test_sac_v import fixed_batch
from tests.conftest import make_cfg
from tests.helpers import assert_close_rounded

GAMMA = 0.9


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make_algo(env, **kwargs) -> TD3:
    torch.manual_seed(0)
    return TD3(env, hidden_sizes=(32, 32), gamma=GAMMA, **kwargs)


def flat(params) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in params.values(True, True)]).clone()


def torchrl_parts(algo: TD3) -> dict:
    loss = algo.loss
    return {
        "critic": flat(loss.qvalue_network_params),
        "actor": flat(loss.actor_network_params),
        "target_actor": flat(loss.target_actor_network_params),
        "target_critic": flat(loss.target_qvalue_network_params),
    }


def fused_parts(algo: FusedTD3) -> dict:
    return {
        "critic": algo.flat_q.clone(),
        "actor": algo.flat_actor.clone(),
        "target_actor": algo.flat_actor_target.clone(),
        "target_critic": algo.flat_q_target.clone(),
    }


@pytest.mark.parametrize("delay", [2, 3])
@pytest.mark.parametrize("cls, parts", [(TD3, torchrl_parts), (FusedTD3, fused_parts)])
def test_actor_and_targets_change_only_every_policy_delay_updates(env, delay, cls, parts):
    torch.manual_seed(0)
    algo = cls(env, hidden_sizes=(32, 32), gamma=GAMMA, policy_delay=delay)
    batch = fixed_batch(env, 17)
    for call in range(2 * delay + 1):
        before = parts(algo)
        algo.update(batch.clone())
        after = parts(algo)
        changed = {k: not torch.equal(before[k], after[k]) for k in before}
        delayed = call % delay == 0  # the 1st, (d+1)-th, ... call
        assert changed == {
            "critic": True,
            "actor": delayed,
            "target_actor": delayed,
            "target_critic": delayed,
        }, call
    assert algo.updates == 2 * delay + 1
    assert algo.state_dict()["updates"] == algo.updates


def _target_actor(loss, obs):
    with loss.target_actor_network_params.to_module(loss.actor_network):
        return loss.actor_network(TensorDict({"observation": obs}, obs.shape[:-1]))["action"]


def _target_q(loss, i, obs, act):
    with loss.target_qvalue_network_params[i].to_module(loss.qvalue_network):
        return loss.qvalue_network.module.net(torch.cat([obs, act], -1)).squeeze(-1)


@pytest.mark.parametrize("noise_clip", [0.5, 1.5])
def test_target_smoothing_noise_is_clipped_then_bounded(env, monkeypatch, noise_clip):
    """Huge N(0, sigma) draws: target actions sit exactly noise_clip from the target actor's,
    then clamped to the action bounds (Eq. 14); the critics' target uses those actions."""
    algo = make_algo(env, policy_noise=1e3, noise_clip=noise_clip)
    loss, batch = algo.loss, fixed_batch(env, 17)
    signs = torch.where(torch.rand(batch["action"].shape) < 0.5, -1.0, 1.0)
    monkeypatch.setattr(torch, "randn_like", lambda t, **kw: signs.clone())
    seen, vmapped = [], loss._vmap_qvalue_network00

    def recording(td, params):  # TD3Loss scores every (s, a) through this vmapped call
        seen.append(td["action"][0].clone())
        return vmapped(td, params)

    loss._vmap_qvalue_network00 = recording
    _, meta = loss.value_loss(batch)
    nxt = batch["next"]
    mu = _target_actor(loss, nxt["observation"]).detach()
    want = (mu + noise_clip * signs).clamp(-1.0, 1.0)
    torch.testing.assert_close(seen[0], want)  # the first Q call scores the next actions
    assert ((seen[0] - mu).abs() <= noise_clip + 1e-6).all()
    q_next = torch.min(*[_target_q(loss, i, nxt["observation"], want) for i in range(2)])
    not_term = 1 - nxt["terminated"].float().squeeze(-1)
    y = nxt["reward"].squeeze(-1) + GAMMA * not_term * q_next
    torch.testing.assert_close(meta["target_value"], y.detach())


def _obs(env, n: int, scale: float = 1.0) -> TensorDict:
    o = env.observation_spec["observation"].shape[-1]
    return TensorDict({"observation": scale * torch.randn(n, o)}, [n])


@pytest.mark.parametrize("impl", ["torchrl", "fused"])
def test_exploration_noise_only_in_random_mode(env, impl):
    if impl == "fused":
        torch.manual_seed(0)
        algo = FusedTD3(env, hidden_sizes=(32, 32), exploration_noise=0.1)
    else:
        algo = make_algo(env, exploration_noise=0.1)
    td = _obs(env, 4000)
    with torch.no_grad():
        clean = algo.actor(td.clone())["action"]
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            deterministic = algo.policy(td.clone())["action"]
        with set_exploration_type(ExplorationType.RANDOM):
            noisy = algo.policy(td.clone())["action"]
    torch.testing.assert_close(deterministic, clean)
    assert (noisy - clean).std().item() == pytest.approx(0.1, rel=0.05)  # 0.1 x half range 1
    assert noisy.abs().max() <= 1.0


@pytest.mark.parametrize("max_val", [1.0, 0.3])
def test_actions_bounded_by_max_val(env, max_val):
    algo = make_algo(env, max_val=max_val)
    with torch.no_grad():
        actions = algo.actor(_obs(env, 1000, scale=1e3))["action"]
    assert actions.abs().max() <= max_val + 1e-6
    assert actions.abs().max() > 0.99 * max_val  # saturated inputs reach the bound


def test_rejects_bad_policy_delay_and_max_val(env):
    with pytest.raises(ValueError, match="policy_delay"):
        make_algo(env, policy_delay=0)
    with pytest.raises(ValueError, match="max_val"):
        make_algo(env, max_val=1.5)


# -- the fused implementation (the default, impl=fused) ------------------------------------


def copy_weights_into_torchrl(fused: FusedTD3, ref: TD3) -> None:
    """Give TorchRL's TD3 the fused one's weights (online and target, actor and critics)."""
    for params, mlp in (
        (ref.loss.actor_network_params, fused.actor_mlp),
        (ref.loss.target_actor_network_params, fused.actor_target),
    ):
        for name, p in mlp.named_parameters():
            layer, kind = name.split(".")
            params["module", "0", "module", layer, kind].data.copy_(p)
    for params, stacked in (
        (ref.loss.qvalue_network_params, fused.q),
        (ref.loss.target_qvalue_network_params, fused.q_target),
    ):
        for i in range(2):
            for j, (w, b) in enumerate(stacked.layers()):
                layer = params[i]["module", "net", str(2 * j)]
                layer["weight"].data.copy_(w[i])
                layer["bias"].data.copy_(b[i, 0])


@pytest.mark.parametrize("policy_noise", [0.2, 1e3])  # 1e3: every smoothing draw clipped
def test_fused_agrees_with_torchrl_step_by_step(env, policy_noise):
    """Same weights and noise: the fused TD3 and TorchRL's give the same losses and weights
    over 5 updates (actor and target steps on the 1st, 3rd and 5th)."""
    kwargs = dict(hidden_sizes=(32, 32), gamma=GAMMA, policy_noise=policy_noise)
    torch.manual_seed(0)
    fused = FusedTD3(env, **kwargs)
    ref = TD3(env, **kwargs)
    copy_weights_into_torchrl(fused, ref)
    for step in range(5):
        batch = fixed_batch(env, 17)
        torch.manual_seed(step)
        a = fused.update(batch.clone())
        torch.manual_seed(step)
        b = ref.update(batch.clone())
        for key in ("loss_qvalue", "loss_actor"):
            assert_close_rounded(a[key], b[key], steps=step + 1, terms=17)
    fused_q0 = fused.q.layers()[0][0][0]
    ref_q0 = ref.loss.qvalue_network_params[0]["module", "net", "0", "weight"]
    assert_close_rounded(fused_q0, ref_q0.data, steps=5, terms=17)
    target_q0 = ref.loss.target_qvalue_network_params[0]["module", "net", "0", "weight"]
    torch.testing.assert_close(fused.q_target.layers()[0][0][0], target_q0.data)


def test_fused_acting_policy_uses_the_trained_actor(env):
    """The collector's policy reads the same weights the actor step trains."""
    torch.manual_seed(0)
    algo = FusedTD3(env, hidden_sizes=(32, 32))
    td = _obs(env, 8)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        before = algo.policy(td.clone())["action"]
    algo.update(fixed_batch(env, 17))
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        after = algo.policy(td.clone())["action"]
        torch.testing.assert_close(after, algo.action_of(algo.actor_mlp, td["observation"]))
    assert not torch.allclose(before, after)


def test_bf16_update_stays_close_to_fp32_and_keeps_fp32_state(env):
    """precision=bf16 (fused): the critic and actor losses and gradients equal fp32's up to
    bf16 rounding of the hidden layers; parameters, gradients and Adam moments stay fp32;
    the torchrl impl refuses it, naming the key."""
    algos = {}
    for precision in ("fp32", "bf16"):
        torch.manual_seed(0)
        algos[precision] = FusedTD3(env, hidden_sizes=(64, 64), precision=precision)
    batch = fixed_batch(env, 64)
    out, grads = {}, {}
    for precision, algo in algos.items():
        torch.manual_seed(1)
        out[precision] = algo.update(batch)  # the first update has an actor step
        grads[precision] = (algo.flat_q.grad.clone(), algo.flat_actor.grad.clone())
    for key in ("loss_qvalue", "loss_actor"):
        assert out["bf16"][key].dtype == torch.float32
        assert out["bf16"][key].item() == pytest.approx(out["fp32"][key].item(), rel=1e-2)
    assert out["bf16"]["loss_qvalue"].item() != out["fp32"]["loss_qvalue"].item()  # bf16 ran
    for mine, theirs in zip(grads["bf16"], grads["fp32"], strict=True):
        assert mine.dtype == torch.float32
        assert 0 < (mine - theirs).norm() / theirs.norm() < 0.05
    bf16 = algos["bf16"]
    assert bf16.flat_q.dtype == bf16.flat_actor.dtype == torch.float32
    assert bf16.critic_optimizer.state[bf16.flat_q]["exp_avg"].dtype == torch.float32
    with pytest.raises(ValueError, match="algo.precision"):
        TD3(env, precision="bf16")
