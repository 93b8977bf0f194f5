"""SAC with a state-value network: Haarnoja et al. 2018 (arXiv 1801.01290), as written, for
K >= 1 seeds in one update.

Networks: a tanh-Gaussian actor, two Q networks, V and a Polyak-averaged target V; only V
has a target network (paper, Sec. 4.2). The losses, each on the full batch:

    J_V(psi)  = E_s[ 1/2 (V(s) - (min_i Q_i(s, a~pi) - alpha log pi(a|s)))^2 ]        (Eq. 5)
    J_Q(th_i) = E_(s,a)[ 1/2 (Q_i(s, a) - (r_s r + gamma (1 - d) V_target(s')))^2 ]  (Eq. 7, 8)
    J_pi(phi) = E_s[ alpha log pi(f(eps; s)|s) - Q(s, f(eps; s)) ]                     (Eq. 12)

d is ``terminated`` (a time-limit truncation still bootstraps). One reparameterised draw
a ~ pi(.|s) serves both Eq. 5 (detached) and Eq. 12.

Temperature and reward scale. The paper has no alpha: it multiplies rewards by a scale r_s
(5 for Ant in the authors' settings: the temperature knob). Both are here, and
``alpha`` is fixed. With alpha = 1 and rewards times r_s, dividing the soft Bellman
equations by r_s shows Q / r_s and V / r_s are the soft values for alpha = 1 / r_s with
unscaled rewards, and J_pi is r_s times the alpha = 1 / r_s objective: same optimum, value
functions scaled by r_s. So reward_scale r_s at alpha 1 is alpha = 1 / r_s up to that
scaling (and Adam is nearly invariant to it).

TorchRL's ``SACLoss`` with a value network is not this paper (it trains each Q on half the
batch and builds V's target from target Qs), so the TorchRL side is our own ``LossModule``
(``sac_v_loss.py``, ``algo=torchrl_sac_v``); the tests run both against the paper.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from sacrl.algos.base import SeedAlgo
from sacrl.algos.policies import gaussian_head, squash, squashed_gaussian_policy
from sacrl.algos.stack import Member

ACTOR_Q = ("min", "q1")


class SACV(SeedAlgo):
    """Actor, twin Q, V and target V; fixed temperature; from conf/algo/sac_v.yaml."""

    keys = ("loss_actor", "loss_qvalue", "loss_value", "alpha", "entropy")
    noise_draws = 1  # a ~ pi(.|s), for Eq. 5 and Eq. 12

    def __init__(self, env, *, hidden_sizes: Sequence[int], lr: float, actor_lr: float | None,
                 critic_lr: float | None, value_lr: float | None, gamma: float, tau: float,
                 alpha: float, reward_scale: float, actor_q: str, seeds: int = 1,
                 device="cpu"):  # fmt: skip
        if actor_q not in ACTOR_Q:
            raise ValueError(f"actor_q must be one of {ACTOR_Q}, got {actor_q!r}")
        super().__init__(env, seeds, device)
        self.gamma, self.tau, self.actor_q = gamma, tau, actor_q
        self.alpha = torch.full((self.seeds,), float(alpha), device=self.device)
        self.reward_scale = float(reward_scale)
        o, a, hidden = self.obs_dim, self.act_dim, list(hidden_sizes)
        # a lone run saves the actor as Sequential(MLP, head)
        self.actor = self.mlp([o, *hidden, 2 * a], prefix="0.")
        self.q = self.mlp([o + a, *hidden, 1], twins=2, lone="stack")
        self.v = self.mlp([o, *hidden, 1])
        self.v_target = self.v.target()
        self.state_parts = {
            "actor": self.actor.flat,
            "q": self.q.flat,
            "v": self.v.flat,
            "v_target": self.v_target.flat,
        }
        groups = [
            (self.actor.flat, actor_lr or lr),
            (self.q.flat, critic_lr or lr),
            (self.v.flat, value_lr or lr),
        ]
        self.optimizer = self.adam("optimizer", groups)
        self.grads = [part.data.grad for part, _ in groups]

    def policy(self, k: int):
        """Seed k's collector policy (as SAC's)."""
        return squashed_gaussian_policy(Member(self.actor, k), self.low, self.high)

    def losses(self, obs, act, reward, next_obs, terminated, noise) -> dict[str, torch.Tensor]:
        """The K seeds' losses, each [K]; inputs lead with the seed axis."""
        with torch.no_grad():  # Eq. 8: r_s r + gamma (1 - d) V_target(s')
            v_next = self.v_target(next_obs).squeeze(-1)
            y = self.reward_scale * reward + self.gamma * (1 - terminated) * v_next
        q_data = self.q(torch.cat([obs, act], -1)).squeeze(-1)
        loss_q = 0.5 * (q_data - y[:, None]).pow(2).mean(-1).sum(-1)  # Eq. 7, each Q on all
        loc, scale = gaussian_head(self.actor(obs))
        act_pi, logp = squash(loc, scale, noise[:, 0], self.low, self.high)
        q_pi = self.q(torch.cat([obs, act_pi], -1), detach=True).squeeze(-1)
        min_q_pi = q_pi.min(1)[0]
        actor_q = min_q_pi if self.actor_q == "min" else q_pi[:, 0]
        alpha = self.alpha[:, None]
        v_target = (min_q_pi - alpha * logp).detach()  # Eq. 5's regression target
        return {
            "loss_actor": (alpha * logp - actor_q).mean(-1),  # Eq. 12
            "loss_qvalue": loss_q,
            "loss_value": 0.5 * (self.v(obs).squeeze(-1) - v_target).pow(2).mean(-1),
            "alpha": self.alpha,
            "entropy": -logp.detach().mean(-1),
        }

    def step(self, *tensors) -> torch.Tensor:
        """One gradient step on every network, then the Polyak step of the target V."""
        terms = ("loss_actor", "loss_qvalue", "loss_value")
        return self.joint_step(tensors, terms, self.v_target, self.v)
