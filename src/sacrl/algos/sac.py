"""SAC with learned (or fixed) temperature: Haarnoja et al. 2018b (arXiv 1812.05905), for
K >= 1 seeds in one update (a lone run is K = 1).

Twin Q networks with Polyak-averaged targets; the critic loss is squared error, as in the
paper, summed over the twins: ``sum_i mean_b (Q_i - y)^2``, twice the paper's J_Q per
network (Adam is invariant to that constant factor). Seed k's actor is member k of a stack
over K, its twin Q networks members 2k and 2k+1 of a stack over 2K, its temperature
``log_alpha[k]``. One backward and one fused Adam step train every network of every seed;
the Polyak step is one ``lerp_``. TorchRL's ``SACLoss`` runs through ``torchrl_loss.py``
(``algo=torchrl_sac``; the tests check both against the paper and each other).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from sacrl.algos.base import SeedAlgo
from sacrl.algos.policies import gaussian_head, squash, squashed_gaussian_policy
from sacrl.algos.stack import Flat, Member


class SAC(SeedAlgo):
    """Actor, twin Q and target twin Q, temperature; hyperparameters from conf/algo/sac.yaml."""

    keys = ("loss_qvalue", "loss_actor", "loss_alpha", "alpha", "entropy")
    noise_draws = 2  # a' ~ pi(.|s') for the target, then a ~ pi(.|s) for actor and alpha

    def __init__(self, env, *, hidden_sizes: Sequence[int], lr: float, actor_lr: float | None,
                 critic_lr: float | None, alpha_lr: float | None, gamma: float, tau: float,
                 alpha_init: float, learn_alpha: bool, target_entropy: float | str,
                 seeds: int = 1, device="cpu"):  # fmt: skip
        super().__init__(env, seeds, device)
        self.gamma, self.tau = gamma, tau
        o, a, hidden = self.obs_dim, self.act_dim, list(hidden_sizes)
        # a lone run saves the actor as Sequential(MLP, head)
        self.actor = self.mlp([o, *hidden, 2 * a], prefix="0.")
        self.q = self.mlp([o + a, *hidden, 1], twins=2, lone="stack")
        self.q_target = self.q.target()
        log_alpha = torch.full((self.seeds,), math.log(alpha_init), device=self.device)
        self.alpha_part = Flat({"log_alpha": log_alpha}, self.seeds, {"log_alpha": ()},
                               grad=learn_alpha, bare=True)  # fmt: skip
        (self.log_alpha,) = self.alpha_part.tensors
        self.target_entropy = float(-a if target_entropy == "auto" else target_entropy)
        self.state_parts = {
            "actor": self.actor.flat,
            "q": self.q.flat,
            "q_target": self.q_target.flat,
            "log_alpha": self.alpha_part,
        }
        groups = [(self.actor.flat, actor_lr or lr), (self.q.flat, critic_lr or lr)]
        if learn_alpha:
            groups.append((self.alpha_part, alpha_lr or lr))
        self.optimizer = self.adam("optimizer", groups)
        self.grads = [part.data.grad for part, _ in groups]

    def policy(self, k: int):
        """Seed k's collector policy: its own actor, exploring with the global RNG (which
        the loop swaps to seed k's stream around seed k's collection)."""
        return squashed_gaussian_policy(Member(self.actor, k), self.low, self.high)

    def sample(self, obs: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Each seed's reparameterised action at ``obs`` [K, B, o] for the noise ``eps``."""
        loc, scale = gaussian_head(self.actor(obs))
        return squash(loc, scale, eps, self.low, self.high)

    def losses(self, obs, act, reward, next_obs, terminated, noise) -> dict[str, torch.Tensor]:
        """The K seeds' loss terms, each [K]; inputs lead with the seed axis."""
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():  # y = r + gamma (1 - d) (min_i Q'_i(s', a') - alpha log pi(a'|s'))
            next_act, next_logp = self.sample(next_obs, noise[:, 0])
            q_next = self.q_target(torch.cat([next_obs, next_act], -1)).squeeze(-1).min(1)[0]
            y = reward + self.gamma * (1 - terminated) * (q_next - alpha[:, None] * next_logp)
        act_pi, logp = self.sample(obs, noise[:, 1])
        q_data = self.q(torch.cat([obs, act], -1)).squeeze(-1)
        q_pi = self.q(torch.cat([obs, act_pi], -1), detach=True).squeeze(-1).min(1)[0]
        entropy_gap = logp.detach() + self.target_entropy
        return {
            "loss_qvalue": (q_data - y[:, None]).pow(2).mean(-1).sum(-1),  # J_Q, both twins
            "loss_actor": (alpha[:, None] * logp - q_pi).mean(-1),  # J_pi
            "loss_alpha": -(self.log_alpha[:, None] * entropy_gap).mean(-1),  # J(alpha)
            "alpha": alpha,
            "entropy": -logp.detach().mean(-1),
        }

    def step(self, *tensors) -> torch.Tensor:
        """One gradient step on every network, then the Polyak step of the target Qs."""
        terms = ("loss_qvalue", "loss_actor", "loss_alpha")
        return self.joint_step(tensors, terms, self.q_target, self.q)
