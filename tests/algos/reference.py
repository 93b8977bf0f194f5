"""Shared by the algorithm tests: a fixed batch and the squashed Gaussian written out."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict

from tests.helpers import assert_close_rounded, update_once


def fixed_batch(env, n: int = 17) -> TensorDict:
    """Random transitions; some truncated but not terminated (those must still bootstrap)."""
    g = torch.Generator().manual_seed(1)
    o, a = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    terminated = torch.rand(n, 1, generator=g) < 0.3
    truncated = ~terminated & (torch.rand(n, 1, generator=g) < 0.3)
    return TensorDict(
        {
            "observation": torch.randn(n, o, generator=g),
            "action": torch.rand(n, a, generator=g) * 2 - 1,
            "next": {
                "observation": torch.randn(n, o, generator=g),
                "reward": torch.randn(n, 1, generator=g),
                "terminated": terminated,
                "truncated": truncated,
                "done": terminated | truncated,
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


def assert_sac_v_update_is_the_paper(algo, nets, batch, actor_q, **settings) -> None:
    """One update of ``algo`` gives ``sac_v_paper_losses`` (``settings``: alpha,
    reward_scale, gamma), its noise drawn from the same seed."""
    with torch.no_grad():
        want = sac_v_paper_losses(nets, batch, 123, actor_q, **settings)
    torch.manual_seed(123)
    got = update_once(algo, batch.clone())
    for key, value in want.items():
        assert_close_rounded(got[key], value, terms=17, msg=key)
    assert abs(got["alpha"].item() - settings["alpha"]) < 1e-6


def sac_v_paper_losses(nets, batch, seed, actor_q, *, alpha, reward_scale, gamma) -> dict:
    """SAC-V's (2018) losses written from the paper. ``nets`` gives ``actor`` (the MLP under
    the Gaussian head), ``q(i, obs, act)``, ``v(obs)`` and ``v_target(obs)``, each [B]."""
    obs, act = batch["observation"], batch["action"]
    torch.manual_seed(seed)  # the update draws one action from pi(.|s), nothing else
    a_pi, logp = squashed_sample(nets["actor"], obs, torch.randn(*act.shape))
    q_pi = [nets["q"](i, obs, a_pi) for i in range(2)]
    min_q_pi = torch.min(*q_pi)
    # Eq. 5: V regressed on min_i Q_i(s, a~pi) - alpha log pi(a|s)
    j_v = 0.5 * (nets["v"](obs) - (min_q_pi - alpha * logp)).pow(2).mean()
    # Eq. 7-8: each Q on the full batch; d = terminated (truncated transitions bootstrap)
    nxt = batch["next"]
    not_term = 1 - nxt["terminated"].float().squeeze(-1)
    y = reward_scale * nxt["reward"].squeeze(-1) + gamma * not_term * nets["v_target"](
        nxt["observation"]
    )
    j_q = sum(0.5 * (nets["q"](i, obs, act) - y).pow(2).mean() for i in range(2))
    # Eq. 12 with the reparameterised action
    q_actor = min_q_pi if actor_q == "min" else q_pi[0]
    j_pi = (alpha * logp - q_actor).mean()
    return {"loss_value": j_v, "loss_qvalue": j_q, "loss_actor": j_pi, "entropy": -logp.mean()}


def agree_step_by_step(native, ref, env, steps: int, keys, batch_size: int = 17) -> None:
    """Same weights (the caller's) and the same noise each step (the global RNG seeded with
    the step): the native and the TorchRL update give the same ``keys`` for ``steps`` steps."""
    for step in range(steps):
        batch = fixed_batch(env, batch_size)
        torch.manual_seed(step)
        a = update_once(native, batch.clone())
        torch.manual_seed(step)
        b = update_once(ref, batch.clone())
        for key in keys:
            assert_close_rounded(a[key], b[key], steps=step + 1, terms=batch_size, msg=key)
