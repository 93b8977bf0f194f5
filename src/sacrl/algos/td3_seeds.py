"""K independent TD3 seeds as one stacked update (``seeds_per_process=K``, issue 8).

Seed k's actor and target actor are member k of ``StackedMLP`` stacks over K members, its
twin critics and their targets members 2k and 2k+1 of stacks over 2K. Each step is a lone
``FusedTD3`` step for every seed at once: a critic step on the summed critic losses, and on
every ``policy_delay``-th step an actor step on the summed actor losses and a Polyak step of
every target. The seeds share the step counter (they run in lockstep); every parameter
belongs to one seed. The target smoothing noise comes in from outside, drawn from each
seed's own RNG stream (``seed_group.py``); a seed's state converts to and from a lone
``FusedTD3``'s (``seed_stack.py``).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch

from sacrl.algos import nets
from sacrl.algos.flat import flatten_
from sacrl.algos.sac_fused import unpack
from sacrl.algos.seed_stack import SeedStack, StackMember, linear_pairs, linears, twin_pairs
from sacrl.algos.stacked import StackedMLP
from sacrl.algos.td3_fused import FusedTD3, delayed_step


class SeedStackedTD3(SeedStack):
    """TD3 for ``k`` seeds with the settings and shapes of the lone ``FusedTD3``
    ``template``; each seed's start is set with ``load_seed_state``."""

    keys = ("loss_actor", "loss_qvalue")

    def __init__(self, template: FusedTD3, k: int):
        super().__init__(template, k)
        lone = template
        self.precision = lone.precision
        self.gamma, self.tau, self.policy_delay = lone.gamma, lone.tau, lone.policy_delay
        self.low, self.high = lone.low, lone.high
        self.policy_noise, self.noise_clip = lone.policy_noise, lone.noise_clip
        layers = linears(lone.actor_mlp)
        hidden = [lin.out_features for lin in layers[:-1]]
        o, a = layers[0].in_features, layers[-1].out_features
        with torch.random.fork_rng(devices=[]):  # placeholders: draw nothing from any stream
            self.actor = StackedMLP(k, o, a, hidden, device=self.device)
            self.actor_target = StackedMLP(k, o, a, hidden, device=self.device)
            self.q = StackedMLP(2 * k, o + a, 1, hidden, device=self.device)
            self.q_target = StackedMLP(2 * k, o + a, 1, hidden, device=self.device)
        for target in (self.actor_target, self.q_target):
            target.requires_grad_(False)
        self.flat_actor = flatten_(self.actor.parameters())
        self.flat_q = flatten_(self.q.parameters())
        self.flat_actor_target = flatten_(self.actor_target.parameters())
        self.flat_q_target = flatten_(self.q_target.parameters())
        self.actor_optimizer = torch.optim.Adam(
            [self.flat_actor], lr=lone.actor_optimizer.param_groups[0]["lr"], fused=True
        )
        self.critic_optimizer = torch.optim.Adam(
            [self.flat_q], lr=lone.critic_optimizer.param_groups[0]["lr"], fused=True
        )
        self.updates = 0  # set from the seeds' checkpoints on resume
        self.last_actor_loss = torch.zeros(k, device=self.device)

    # -- the networks of one seed, as views into the stacks -----------------------------
    def _pairs(self, k: int, lone: FusedTD3) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return [
            *linear_pairs(self.actor, lone.actor_mlp, k),
            *linear_pairs(self.actor_target, lone.actor_target, k),
            *twin_pairs(self.q, lone.q, k),
            *twin_pairs(self.q_target, lone.q_target, k),
        ]

    def _optimizers(self) -> dict:
        lone = self.template
        return {
            "actor_optimizer": (lone.actor_optimizer, self.actor_optimizer),
            "critic_optimizer": (lone.critic_optimizer, self.critic_optimizer),
        }

    def _extra_to_lone(self, k: int, lone: FusedTD3) -> None:
        lone.updates = self.updates
        lone.last_actor_loss = self.last_actor_loss[k].clone()

    def _extra_from_lone(self, k: int, lone: FusedTD3) -> None:
        """The step counter is the group's: a seed's checkpoint sets it (all seeds of a
        group stop at the same update), a fresh seed (update 0) leaves it."""
        if not self.updates:
            self.updates = lone.updates
        elif lone.updates not in (0, self.updates):
            raise ValueError(f"seed {k} is at update {lone.updates}, its group at {self.updates}")
        self.last_actor_loss[k] = lone.last_actor_loss

    # -- acting --------------------------------------------------------------------------
    def seed_policy(self, k: int, env):
        """The collector's policy for seed k: its own actor with Gaussian exploration from
        the global RNG (which ``seed_group`` swaps to seed k's stream)."""
        lone = self.template
        return nets.tanh_exploration_policy(
            StackMember(self.actor, k), env, lone.exploration_noise, self.device, lone.max_val
        )

    # -- the update ----------------------------------------------------------------------
    def draw_noise(self, updates: int, batch_size: int) -> torch.Tensor:
        """The target smoothing noise of ``updates`` updates of one seed, [updates, B, act]
        (unscaled N(0, 1)): one draw per update from the global RNG on the CPU, in a lone
        ``FusedTD3``'s order."""
        a = self.low.numel()
        return torch.stack([torch.randn(batch_size, a) for _ in range(updates)])

    def critic_loss(self, obs, act, reward, next_obs, terminated, noise) -> torch.Tensor:
        """Each seed's sum_i mean_b (Q_i(s, a) - y)^2 as ``FusedTD3.critic_loss``: [K]."""
        noise = (noise * self.policy_noise).clamp(-self.noise_clip, self.noise_clip)
        with torch.no_grad():
            next_act = self.template.action_of(self.actor_target, next_obs) + noise
            next_act = next_act.clamp(self.low, self.high)
            q_next = self.twin(self.q_target.layers(), next_obs, next_act).min(1)[0]
            y = reward + self.gamma * (1 - terminated) * q_next
        q = self.twin(self.q.layers(), obs, act)
        return (q - y[:, None]).pow(2).mean(-1).sum(-1)

    def actor_loss(self, obs: torch.Tensor) -> torch.Tensor:
        """Each seed's -mean Q_1(s, mu(s)), its critics held fixed: [K]."""
        x = torch.cat([obs, self.template.action_of(self.actor, obs)], -1)
        q1 = [(w[0::2].detach(), b[0::2].detach()) for w, b in self.q.layers()]
        return -StackedMLP.apply_layers(q1, x).squeeze(-1).mean(-1)

    def update(self, batches: Sequence, noise: torch.Tensor) -> torch.Tensor:
        """One TD3 step of every seed: ``batches[k]`` is seed k's batch, ``noise[k]`` its
        smoothing noise. Returns [K, 2]: each seed's (latest actor loss, critic loss)."""
        seeds = [unpack(b, self.device) for b in batches]
        obs, act, reward, next_obs, terminated = [torch.stack(p) for p in zip(*seeds, strict=True)]
        noise = noise.to(self.device)
        loss_q = delayed_step(
            self,
            lambda: self.critic_loss(obs, act, reward, next_obs, terminated, noise),
            lambda: self.actor_loss(obs),
        )
        return torch.stack([self.last_actor_loss, loss_q], -1)
