"""Shared by the algorithm tests: a fixed batch and the squashed Gaussian written out."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict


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
