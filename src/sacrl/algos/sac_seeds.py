"""K independent SAC seeds as one stacked update (``seeds_per_process=K``, issue 8).

Seed k's actor is member k of a ``StackedMLP`` over K members, its twin Q networks are
members 2k and 2k+1 of one over 2K, its temperature is ``log_alpha[k]``. One update sums the
K seeds' losses: every parameter belongs to one seed, so each seed's gradients, Adam moments
and targets are exactly what its own losses give, whatever the other seeds hold. The update
draws no random numbers: each seed's noise comes in from outside, drawn from that seed's
own RNG stream (``seed_group.py``).

Each seed's state converts to and from a lone ``FusedSAC``'s state (``seed_stack.py``), so
a seed's checkpoint is an ordinary one: it resumes alone, loads in ``sacrl.evaluate``, and
serves as ``init_from``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from sacrl.algos import nets
from sacrl.algos.flat import flatten_
from sacrl.algos.sac_fused import KEYS, FusedSAC, squash, unpack
from sacrl.algos.seed_stack import SeedStack, StackMember, linear_pairs, linears, twin_pairs
from sacrl.algos.stacked import StackedMLP


class SeedStackedSAC(SeedStack):
    """SAC for ``k`` seeds with the settings and shapes of the lone ``FusedSAC``
    ``template``; each seed's start is set with ``load_seed_state`` (the group owns
    ``template`` from then on: every state conversion goes through it)."""

    keys = KEYS

    def __init__(self, template: FusedSAC, k: int):
        super().__init__(template, k)
        lone = template
        self.gamma, self.tau = lone.gamma, lone.tau
        self.low, self.high = lone.low, lone.high
        self.target_entropy = lone.target_entropy
        self.learn_alpha = lone.log_alpha.requires_grad
        layers = linears(lone.actor_net)
        hidden = [lin.out_features for lin in layers[:-1]]
        o, two_a = layers[0].in_features, layers[-1].out_features
        with torch.random.fork_rng(devices=[]):  # placeholders: draw nothing from any stream
            self.actor = StackedMLP(self.k, o, two_a, hidden, device=self.device)
            self.q = StackedMLP(2 * self.k, o + two_a // 2, 1, hidden, device=self.device)
            self.q_target = StackedMLP(2 * self.k, o + two_a // 2, 1, hidden, device=self.device)
        self.q_target.requires_grad_(False)
        self.log_alpha = torch.zeros(self.k, device=self.device, requires_grad=self.learn_alpha)
        self.flat_actor = flatten_(self.actor.parameters())
        self.flat_q = flatten_(self.q.parameters())
        self.flat_q_target = flatten_(self.q_target.parameters())
        groups = [
            {"params": [self.flat_actor], **_lr(lone, 0)},
            {"params": [self.flat_q], **_lr(lone, 1)},
        ]
        if self.learn_alpha:
            self.log_alpha.grad = torch.zeros_like(self.log_alpha)
            groups.append({"params": [self.log_alpha], **_lr(lone, 2)})
        self.grads = [g["params"][0].grad for g in groups]
        self.optimizer = torch.optim.Adam(groups, fused=True)

    # -- the networks of one seed, as views into the stacks -----------------------------
    def _pairs(self, k: int, lone: FusedSAC) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return [
            *linear_pairs(self.actor, lone.actor_net, k),
            *twin_pairs(self.q, lone.q, k),
            *twin_pairs(self.q_target, lone.q_target, k),
            (self.log_alpha[k], lone.log_alpha),
        ]

    def _optimizers(self) -> dict:
        return {"optimizer": (self.template.optimizer, self.optimizer)}

    # -- acting --------------------------------------------------------------------------
    def seed_policy(self, k: int, env):
        """The collector's policy for seed k: its own actor, exploring with the global RNG
        (which ``seed_group`` swaps to seed k's stream around seed k's collection)."""
        actor = nn.Sequential(StackMember(self.actor, k), nets.ClampedGaussianHead())
        return nets.squashed_gaussian_policy(actor, env, self.device)

    # -- the update ----------------------------------------------------------------------
    def draw_noise(self, updates: int, batch_size: int) -> torch.Tensor:
        """The noise of ``updates`` updates of one seed, [updates, 2, B, act]: the next-state
        and the current-state action draws. From the global RNG, on the CPU: the stream of
        the seed in turn (``seed_group.SeedStream``), whatever the device. One draw per
        action batch, in a lone ``FusedSAC``'s order, so a seed sees a lone run's numbers
        (one larger draw would give others: torch fills blocks of 16 differently)."""
        a = self.low.numel()
        draws = [torch.randn(batch_size, a) for _ in range(2 * updates)]
        return torch.stack(draws).view(updates, 2, batch_size, a)

    def losses(self, obs, act, reward, next_obs, terminated, noise) -> dict[str, torch.Tensor]:
        """The K seeds' SAC losses, each [K]; inputs lead with the seed dim, noise [K, 2, B, a]."""
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            next_act, next_logp = self._sample(next_obs, noise[:, 0])
            q_next = self.twin(self.q_target.layers(), next_obs, next_act).min(1)[0]
            y = reward + self.gamma * (1 - terminated) * (q_next - alpha[:, None] * next_logp)
        act_pi, logp = self._sample(obs, noise[:, 1])
        q_data = self.twin(self.q.layers(), obs, act)
        frozen = [(w.detach(), b.detach()) for w, b in self.q.layers()]
        q_pi = self.twin(frozen, obs, act_pi).min(1)[0]
        return {
            "loss_qvalue": (q_data - y[:, None]).pow(2).mean(-1).sum(-1),
            "loss_actor": (alpha[:, None] * logp - q_pi).mean(-1),
            "loss_alpha": -(self.log_alpha[:, None] * (logp.detach() + self.target_entropy)).mean(
                -1
            ),
            "alpha": alpha,
            "entropy": -logp.detach().mean(-1),
        }

    def _sample(self, obs, eps):
        loc, scale = nets.ClampedGaussianHead()(self.actor(obs))
        return squash(loc, scale, eps, self.low, self.high)

    def update(self, batches: Sequence, noise: torch.Tensor) -> torch.Tensor:
        """One gradient step of every seed: ``batches[k]`` is seed k's batch, ``noise[k]``
        its noise. Returns [K, len(KEYS)]: each seed's loss terms, alpha and entropy."""
        seeds = [unpack(b, self.device) for b in batches]
        tensors = [torch.stack(parts) for parts in zip(*seeds, strict=True)]
        with self.template.precision:
            out = self.losses(*tensors, noise.to(self.device))
        torch._foreach_zero_(self.grads)
        (out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]).sum().backward()
        self.optimizer.step()
        with torch.no_grad():
            self.flat_q_target.lerp_(self.flat_q, self.tau)
        return torch.stack([out[key].detach() for key in KEYS], -1)


def _lr(lone: FusedSAC, index: int) -> dict:
    return {"lr": lone.optimizer.param_groups[index]["lr"]}
