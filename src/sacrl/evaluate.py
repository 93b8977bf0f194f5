"""Deterministic evaluation: M episodes of the policy's mean action on a separate env."""

from __future__ import annotations

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

MAX_EPISODE_STEPS = 100_000  # a safety net; episodes end through the env's own time limit


@torch.no_grad()
def evaluate(env, policy, episodes: int, seed: int) -> dict[str, float]:
    """Mean, std, min, max return and mean length over ``episodes`` episodes.

    The env is reseeded with ``seed`` each time, so every evaluation point sees the same
    start states (lower variance across points, and exact on resume).
    """
    env.set_seed(seed)
    returns, lengths = [], []
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            td = env.rollout(MAX_EPISODE_STEPS, policy, break_when_any_done=True)
            returns.append(td["next", "episode_reward"][-1].sum())
            lengths.append(td["next", "step_count"][-1].sum())
    r = torch.stack(returns).double()
    return {
        "eval/return_mean": r.mean().item(),
        "eval/return_std": r.std(unbiased=False).item(),
        "eval/return_min": r.min().item(),
        "eval/return_max": r.max().item(),
        "eval/length_mean": torch.stack(lengths).double().mean().item(),
    }
