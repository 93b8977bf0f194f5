"""TD3: delayed actor and target updates, clipped target smoothing, exploration noise; the
native TD3 (algo=td3) and TorchRL's TD3Loss through the adapter (algo=torchrl_td3)."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.algos.stack import Member
from sacrl.algos.td3 import TD3
from sacrl.envs import make_env
from tests.algos.reference import agree_step_by_step, fixed_batch
from tests.conftest import make_cfg
from tests.helpers import assert_close_rounded, build_algo, update_once

GAMMA = 0.9
LOSS_KEYS = ("policy_noise", "noise_clip")  # the TorchRL loss's own arguments


@pytest.fixture(scope="module")
def env():
    return make_env(make_cfg().env, seed=0)


def make(env, name: str = "td3", hidden=(32, 32), **kwargs):
    torch.manual_seed(0)
    if name == "td3":
        return build_algo("td3", env, hidden_sizes=hidden, gamma=GAMMA, **kwargs)
    over = [f"loss.{k}={v}" for k, v in kwargs.items() if k in LOSS_KEYS]
    if "max_val" in kwargs:
        over.append(f"networks.actor_network.max_val={kwargs.pop('max_val')}")
    own = {k: v for k, v in kwargs.items() if k not in LOSS_KEYS}
    return build_algo("torchrl_td3", env, *over, hidden_sizes=hidden, gamma=GAMMA, **own)


def flat(params) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in params.values(True, True)]).clone()


def parts(algo) -> dict:
    if isinstance(algo, TD3):
        nets = ("q", "actor", "actor_target", "q_target")
        return {n: getattr(algo, n).flat.data.clone() for n in nets}
    loss = algo.loss
    return {
        "q": flat(loss.qvalue_network_params),
        "actor": flat(loss.actor_network_params),
        "actor_target": flat(loss.target_actor_network_params),
        "q_target": flat(loss.target_qvalue_network_params),
    }


@pytest.mark.parametrize("delay", [2, 3])
@pytest.mark.parametrize("name", ["td3", "torchrl_td3"])
def test_actor_and_targets_change_only_every_policy_delay_updates(env, delay, name):
    algo = make(env, name, policy_delay=delay)
    batch = fixed_batch(env, 17)
    for call in range(2 * delay + 1):
        before = parts(algo)
        update_once(algo, batch.clone())
        after = parts(algo)
        changed = {k: not torch.equal(before[k], after[k]) for k in before}
        delayed = call % delay == 0  # the 1st, (d+1)-th, ... call
        assert changed == {"q": True, "actor": delayed, "actor_target": delayed,
                           "q_target": delayed}, call  # fmt: skip
    assert algo.updates == 2 * delay + 1
    assert algo.seed_state(0)["updates"] == algo.updates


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
    algo = make(env, "torchrl_td3", policy_noise=1e3, noise_clip=noise_clip)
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


def clean_action(algo, td: TensorDict) -> torch.Tensor:
    """The actor's action without exploration noise."""
    if isinstance(algo, TD3):
        return algo.act_mid + algo.act_half * torch.tanh(Member(algo.actor, 0)(td["observation"]))
    return algo.loss.actor_network(td.clone())["action"]


@pytest.mark.parametrize("name", ["torchrl_td3", "td3"])
def test_exploration_noise_only_in_random_mode(env, name):
    algo = make(env, name, exploration_noise=0.1) if name == "td3" else make(env, name)
    td, policy = _obs(env, 4000), algo.policy(0)
    with torch.no_grad():
        clean = clean_action(algo, td)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            deterministic = policy(td.clone())["action"]
        with set_exploration_type(ExplorationType.RANDOM):
            noisy = policy(td.clone())["action"]
    torch.testing.assert_close(deterministic, clean)
    assert (noisy - clean).std().item() == pytest.approx(0.1, rel=0.05)  # 0.1 x half range 1
    assert noisy.abs().max() <= 1.0


@pytest.mark.parametrize("name", ["torchrl_td3", "td3"])
@pytest.mark.parametrize("max_val", [1.0, 0.3])
def test_actions_bounded_by_max_val(env, max_val, name):
    algo = make(env, name, max_val=max_val)
    with torch.no_grad():
        actions = clean_action(algo, _obs(env, 1000, scale=1e3))
    assert actions.abs().max() <= max_val + 1e-6
    assert actions.abs().max() > 0.99 * max_val  # saturated inputs reach the bound


@pytest.mark.parametrize("name", ["torchrl_td3", "td3"])
def test_rejects_bad_policy_delay_and_max_val(env, name):
    with pytest.raises(ValueError, match="policy_delay"):
        make(env, name, policy_delay=0)
    with pytest.raises(ValueError, match="max_val"):
        make(env, name, max_val=1.5)


def copy_into_torchrl(native: TD3, ref) -> None:
    """Give TorchRL's TD3Loss the native one's weights (online and target, actor, critics)."""
    lone = native.seed_state(0)
    for params, key in ((ref.loss.actor_network_params, "actor"),
                        (ref.loss.target_actor_network_params, "actor_target")):  # fmt: skip
        for name, p in lone[key].items():
            layer, kind = name.split(".")
            params["module", "0", "module", layer, kind].data.copy_(p)
    for params, stack in ((ref.loss.qvalue_network_params, native.q),
                          (ref.loss.target_qvalue_network_params, native.q_target)):  # fmt: skip
        for i in range(2):
            for j, (w, b) in enumerate(stack.layers):
                layer = params[i]["module", "net", str(2 * j)]
                layer["weight"].data.copy_(w[i])
                layer["bias"].data.copy_(b[i, 0])


@pytest.mark.parametrize("policy_noise", [0.2, 1e3])  # 1e3: every smoothing draw clipped
def test_native_agrees_with_torchrl_step_by_step(env, policy_noise):
    """Same weights and noise: the native TD3 and TorchRL's give the same losses and weights
    over 5 updates (actor and target steps on the 1st, 3rd and 5th)."""
    native = make(env, "td3", policy_noise=policy_noise)
    ref = make(env, "torchrl_td3", policy_noise=policy_noise)
    copy_into_torchrl(native, ref)
    agree_step_by_step(native, ref, env, 5, ("loss_qvalue", "loss_actor"))
    ref_q0 = ref.loss.qvalue_network_params[0]["module", "net", "0", "weight"]
    assert_close_rounded(native.q.layers[0][0][0], ref_q0.data, steps=5, terms=17)
    target_q0 = ref.loss.target_qvalue_network_params[0]["module", "net", "0", "weight"]
    torch.testing.assert_close(native.q_target.layers[0][0][0], target_q0.data)


def test_acting_policy_uses_the_trained_actor(env):
    """The collector's policy reads the same weights the actor step trains."""
    algo = make(env)
    td, policy = _obs(env, 8), algo.policy(0)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        before = policy(td.clone())["action"]
    update_once(algo, fixed_batch(env, 17))
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        after = policy(td.clone())["action"]
        torch.testing.assert_close(after, algo.action_of(algo.actor, td["observation"][None])[0])
    assert not torch.allclose(before, after)


@pytest.mark.parametrize(
    "seeds, n, hidden",
    [(1, 17, (32, 32)), (1, 100, (32, 32)), (2, 256, (32, 32)), (1, 256, (400, 300))],
)
def test_gradients_by_hand_are_autograds_bit_for_bit(env, seeds, n, hidden):
    """fp32 TD3 computes its critics' and actor's gradients without autograd
    (``backward_by_hand``; one member's layers through ``F.linear``, several batched): over
    5 updates, 3 with an actor step, every network, Adam moment and loss is the one autograd
    gives, exactly (batch sizes that are and are not powers of two, 1 and 2 seeds, and the
    default networks and batch, where MKL picks the kernels a run gets)."""
    runs = {}
    for by_hand in (True, False):
        torch.manual_seed(0)
        algo = build_algo("td3", env, hidden_sizes=hidden, gamma=GAMMA, seeds=seeds)
        algo.by_hand = by_hand
        batches = [fixed_batch(env, n) for _ in range(seeds)]
        batches[-1]["next", "reward"] += 1.0  # the seeds' batches differ
        torch.manual_seed(1)
        losses = []
        for _ in range(5):
            noise = algo.draw_noise(1, n)[0]
            out = algo.update(batches, [noise] * seeds)
            losses.append(torch.stack([out["loss_qvalue"], out["loss_actor"]]))
        opt = algo.critic_optimizer.state[algo.q.flat.data]
        opt_actor = algo.actor_optimizer.state[algo.actor.flat.data]
        moments = [o[m] for o in (opt, opt_actor) for m in ("exp_avg", "exp_avg_sq")]
        runs[by_hand] = (parts(algo), torch.stack(losses), *moments)
    mine, theirs = runs[True], runs[False]
    for name in mine[0]:
        assert torch.equal(mine[0][name], theirs[0][name]), name
    for a, b in zip(mine[1:], theirs[1:], strict=True):
        assert torch.equal(a, b)
    assert not torch.equal(runs[True][0]["q"], build_q_at_start(env, seeds, hidden))  # trained


def build_q_at_start(env, seeds, hidden):
    torch.manual_seed(0)
    return build_algo("td3", env, hidden_sizes=hidden, gamma=GAMMA, seeds=seeds).q.flat.data
