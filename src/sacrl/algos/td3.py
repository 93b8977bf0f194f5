"""TD3: Fujimoto et al. 2018 (arXiv 1802.09477), for K >= 1 seeds in one update.

Clipped double Q (Sec. 4.2), target policy smoothing with noise N(0, 0.2) clipped at 0.5
(Sec. 5.3) and delayed policy updates (Sec. 5.2), in Algorithm 1's order: a critic step on
every call; on the 1st, (d+1)-th, ... call an actor step on -Q_1(s, mu(s)) with the
just-updated critics, then a Polyak step of the target actor and target critics. Noise
scales are fractions of the half action range, as in the authors' code (``policy_noise *
max_action``). The critic loss is squared error summed over the two critics: 2 x the
paper's mean-squared TD error per critic, to which Adam is invariant. The actor is
``max_val * tanh`` on the action bounds; max_val = 1 spans them.

Seed k's actor and target actor are member k of stacks over K, its critics and their targets
members 2k and 2k+1 of stacks over 2K; the seeds share the step counter (they run in
lockstep). The critic and actor steps compute their gradients without autograd
(``StackedMLP.backward_by_hand``: the same kernels, so the same numbers bit for bit as
``critic_loss`` and ``actor_loss`` through autograd, about 15% off the critics' forward and
backward; ``by_hand = False`` takes autograd's path, which the tests compare). TorchRL's
``TD3Loss`` runs
through ``torchrl_loss.py`` (``algo=torchrl_td3``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from sacrl.algos.base import SeedAlgo, adam_step
from sacrl.algos.policies import tanh_exploration_policy
from sacrl.algos.stack import Member, StackedMLP


class TD3(SeedAlgo):
    """Twin critics, delayed actor and targets, clipped target smoothing, exploration noise;
    hyperparameters from conf/algo/td3.yaml. ``update`` runs three named sub-steps."""

    keys = ("loss_actor", "loss_qvalue")  # loss_actor: the latest actor step's
    noise_draws = 1  # the target policy smoothing noise (Eq. 14)

    def __init__(self, env, *, hidden_sizes: Sequence[int], lr: float, actor_lr: float | None,
                 critic_lr: float | None, gamma: float, tau: float, policy_noise: float,
                 noise_clip: float, policy_delay: int, exploration_noise: float,
                 max_val: float, seeds: int = 1, device="cpu"):  # fmt: skip
        if int(policy_delay) < 1:
            raise ValueError(f"policy_delay must be >= 1, got {policy_delay}")
        if not 0 < max_val <= 1:
            raise ValueError(f"max_val must be in (0, 1], got {max_val}")
        super().__init__(env, seeds, device)
        self.gamma, self.tau, self.policy_delay = gamma, tau, int(policy_delay)
        self.exploration_noise, self.max_val = exploration_noise, max_val
        o, a, hidden = self.obs_dim, self.act_dim, list(hidden_sizes)
        self.actor = self.mlp([o, *hidden, a])
        self.actor_target = self.actor.target()
        self.q = self.mlp([o + a, *hidden, 1], twins=2, lone="stack")
        self.q_target = self.q.target()
        half_range = (self.high - self.low) / 2
        self.act_mid, self.act_half = (self.high + self.low) / 2, max_val * half_range
        self.policy_noise = policy_noise * half_range  # fractions of the half action range
        self.noise_clip = noise_clip * half_range
        self.state_parts = {
            "actor": self.actor.flat,
            "actor_target": self.actor_target.flat,
            "q": self.q.flat,
            "q_target": self.q_target.flat,
        }
        self.actor_optimizer = self.adam("actor_optimizer", [(self.actor.flat, actor_lr or lr)])
        self.critic_optimizer = self.adam("critic_optimizer", [(self.q.flat, critic_lr or lr)])
        self.updates = 0  # steps taken; the actor steps when updates % policy_delay == 0
        # the critics' and the actor's gradients without autograd (the same numbers, faster)
        self.by_hand = True
        self.last_actor_loss = torch.zeros(self.seeds, device=self.device)

    def policy(self, k: int):
        """Seed k's collector policy: its own actor with Gaussian exploration from the
        global RNG (which the loop swaps to seed k's stream)."""
        member = Member(self.actor, k)
        return tanh_exploration_policy(
            member, self.low, self.high, self.exploration_noise, self.max_val
        )

    def action_of(self, actor: StackedMLP, obs: torch.Tensor) -> torch.Tensor:
        """mid + half tanh(actor(obs)): each seed's bounded action, obs [K, B, o]."""
        return self.act_mid + self.act_half * torch.tanh(actor(obs).float())

    def td_target(self, reward, next_obs, terminated, noise) -> torch.Tensor:
        """y = r + gamma (1 - d) min_i Q'_i(s', a'), a' = clamp(mu'(s') + clamp(noise, -c,
        c)) (Eq. 14), without gradients: [K, B]."""
        noise = (noise * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)
        with torch.no_grad():
            next_act = self.action_of(self.actor_target, next_obs) + noise
            next_act = next_act.clamp(self.low, self.high)
            q_next = self.q_target(torch.cat([next_obs, next_act], -1)).squeeze(-1).min(1)[0]
            return reward + self.gamma * (1 - terminated) * q_next

    def critic_loss(self, obs, act, reward, next_obs, terminated, noise) -> torch.Tensor:
        """Each seed's sum_i mean_b (Q_i(s, a) - y)^2 for ``td_target``'s y: [K]."""
        y = self.td_target(reward, next_obs, terminated, noise)
        q = self.q(torch.cat([obs, act], -1)).squeeze(-1)
        return (q - y[:, None]).pow(2).mean(-1).sum(-1)

    def actor_loss(self, obs: torch.Tensor) -> torch.Tensor:
        """Each seed's -mean Q_1(s, mu(s)), its critics held fixed: [K]."""
        x = torch.cat([obs, self.action_of(self.actor, obs)], -1)
        return -self.q(x, detach=True, twin=0).squeeze(-1).mean(-1)

    def step(self, obs, act, reward, next_obs, terminated, noise) -> torch.Tensor:
        """Algorithm 1's step; ``loss_actor`` repeats the latest actor loss between actor
        steps, so every step reports the same keys."""
        loss_q = self.update_critic(obs, act, reward, next_obs, terminated, noise[:, 0])
        if self.updates % self.policy_delay == 0:
            self.last_actor_loss = self.update_actor(obs)
            self.update_targets()
        self.updates += 1
        return torch.stack([self.last_actor_loss, loss_q], -1)

    def update_critic(self, obs, act, reward, next_obs, terminated, noise) -> torch.Tensor:
        if self.by_hand:
            loss = self.critic_grads_by_hand(obs, act, reward, next_obs, terminated, noise)
        else:
            loss = self.critic_loss(obs, act, reward, next_obs, terminated, noise)
            self.q.flat.data.grad.zero_()
            loss.sum().backward()
        adam_step(self.critic_optimizer)
        return loss.detach()

    def critic_grads_by_hand(self, obs, act, reward, next_obs, terminated, noise):
        """``critic_loss`` and its gradients in the critics' buffer, those of ``backward()``
        bit for bit, the loss's own gradient 2 (Q_i - y) / B written out."""
        y = self.td_target(reward, next_obs, terminated, noise)
        q, kept = self.q.forward_kept(torch.cat([obs, act], -1))
        err = q.squeeze(-1) - y[:, None]  # [K, 2, B]
        self.q.backward_by_hand(kept, (err * (2.0 / err.shape[-1])).unsqueeze(-1))
        return err.pow(2).mean(-1).sum(-1)

    def update_actor(self, obs: torch.Tensor) -> torch.Tensor:
        if self.by_hand:
            loss = self.actor_grads_by_hand(obs)
        else:
            loss = self.actor_loss(obs)
            self.actor.flat.data.grad.zero_()
            loss.sum().backward()
        adam_step(self.actor_optimizer)
        return loss.detach()

    def actor_grads_by_hand(self, obs: torch.Tensor) -> torch.Tensor:
        """``actor_loss`` and its gradients in the actor's buffer, those of ``backward()``
        bit for bit: d(-mean Q_1)/dQ_1 = -1/B back through Q_1 to its action input (the
        critic's weights get none), the bound (half range, ``tanh_backward``), the actor."""
        out, kept_actor = self.actor.forward_kept(obs)
        squashed = torch.tanh(out)
        act = self.act_mid + self.act_half * squashed
        q, kept_q = self.q.forward_kept(torch.cat([obs, act], -1), twin=0)
        grad_q = torch.full_like(q, -1.0 / q.shape[-2])
        grad_x = self.q.backward_by_hand(kept_q, grad_q, twin=0, weights=False, inputs=True)
        grad_act = grad_x[..., obs.shape[-1] :] * self.act_half
        grad_out = torch.ops.aten.tanh_backward(grad_act, squashed)
        self.actor.backward_by_hand(kept_actor, grad_out)
        return -q.squeeze(-1).mean(-1)

    def update_targets(self) -> None:
        with torch.no_grad():
            self.actor_target.flat.data.lerp_(self.actor.flat.data, self.tau)
            self.q_target.flat.data.lerp_(self.q.flat.data, self.tau)

    def seed_state(self, k: int) -> dict:
        last = self.last_actor_loss[k].detach().cpu().clone()
        return {**super().seed_state(k), "updates": self.updates, "last_actor_loss": last}

    def load_seed_state(self, k: int, state: dict) -> None:
        """The step counter is the seeds' shared one: a seed's checkpoint sets it (all
        seeds of a group stop at the same update), a fresh seed (update 0) leaves it."""
        super().load_seed_state(k, state)
        updates = int(state["updates"])
        if self.seeds == 1 or not self.updates:
            self.updates = updates
        elif updates not in (0, self.updates):
            raise ValueError(f"seed {k} is at update {updates}, its group at {self.updates}")
        self.last_actor_loss[k] = state["last_actor_loss"].to(self.device)
