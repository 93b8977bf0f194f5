"""K independent SAC seeds as one stacked update (``seeds_per_process=K``, issue 8).

Seed k's actor is member k of a ``StackedMLP`` over K members, its twin Q networks are
members 2k and 2k+1 of one over 2K, its temperature is ``log_alpha[k]``. One update sums the
K seeds' losses: every parameter belongs to one seed, so each seed's gradients, Adam moments
and targets are exactly what its own losses give, whatever the other seeds hold. The update
draws no random numbers: each seed's noise comes in from outside, drawn from that seed's
own RNG stream (``seed_group.py``).

Each seed's state converts to and from a lone ``FusedSAC``'s state (``seed_state`` /
``load_seed_state``), so a seed's checkpoint is an ordinary one: it resumes alone, loads in
``sacrl.evaluate``, and serves as ``init_from``.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import torch
from torch import nn

from sacrl.algos import nets
from sacrl.algos.flat import flatten_
from sacrl.algos.sac_fused import KEYS, FusedSAC, squash, unpack
from sacrl.algos.stacked import StackedMLP


class SeedStackedSAC:
    """SAC for ``k`` seeds with the settings and shapes of the lone ``FusedSAC``
    ``template``; each seed's start is set with ``load_seed_state`` (the group owns
    ``template`` from then on: every state conversion goes through it)."""

    def __init__(self, template: FusedSAC, k: int):
        lone = template
        self.k = k
        self.device = lone.device
        self.gamma, self.tau = lone.gamma, lone.tau
        self.low, self.high = lone.low, lone.high
        self.target_entropy = lone.target_entropy
        self.learn_alpha = lone.log_alpha.requires_grad
        linears = _linears(lone.actor_net)
        hidden = [lin.out_features for lin in linears[:-1]]
        o, two_a = linears[0].in_features, linears[-1].out_features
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
        self.template = lone  # the lone layout every seed's state converts to

    # -- the networks of one seed, as views into the stacks -----------------------------
    def _pairs(self, k: int, lone: FusedSAC) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(stacked slice of seed k, the lone parameter it corresponds to), every network."""
        pairs = []
        for j, lin in enumerate(_linears(lone.actor_net)):
            pairs += [
                (self.actor.weights[j][k], lin.weight),
                (self.actor.biases[j][k, 0], lin.bias),
            ]
        for stack, mine in ((self.q, lone.q), (self.q_target, lone.q_target)):
            for group, own in ((stack.weights, mine.weights), (stack.biases, mine.biases)):
                pairs += [(g[2 * k : 2 * k + 2], p) for g, p in zip(group, own, strict=True)]
        return pairs

    def seed_state(self, k: int) -> dict:
        """Seed k's state in a lone ``FusedSAC``'s format (fresh tensors)."""
        lone = self.template
        with torch.no_grad():
            for mine, theirs in self._pairs(k, lone):
                theirs.copy_(mine.reshape(theirs.shape))
            lone.log_alpha.copy_(self.log_alpha[k])
        state = lone.state_dict()
        optimizer = {
            "state": self._moments(k, to_lone=True),  # fresh tensors already
            "param_groups": copy.deepcopy(state.pop("optimizer")["param_groups"]),
        }
        return {**copy.deepcopy(state), "optimizer": optimizer}

    def load_seed_state(self, k: int, state: dict) -> None:
        """Set seed k from a lone ``FusedSAC`` state (a checkpoint or an ``init_from``)."""
        lone = self.template
        lone.load_state_dict(state)
        with torch.no_grad():
            for mine, theirs in self._pairs(k, lone):
                mine.copy_(theirs.reshape(mine.shape))
            self.log_alpha[k] = lone.log_alpha
        self._moments(k, to_lone=False)

    def _moments(self, k: int, to_lone: bool) -> dict:
        """Adam's moments of seed k, copied out to (or in from) the template's optimiser.

        The lone and the group optimisers list their flat buffers in the same order, and
        each buffer's moments are laid out like the buffer itself, so seed k's part of a
        moment is found through the same views as its parameters."""
        lone_opt, out = self.template.optimizer, {}
        lone_params = [g["params"][0] for g in lone_opt.param_groups]
        group_params = [g["params"][0] for g in self.optimizer.param_groups]
        for index, (lp, gp) in enumerate(zip(lone_params, group_params, strict=True)):
            src = self.optimizer.state.get(gp) if to_lone else lone_opt.state.get(lp)
            if not src:
                continue
            if to_lone:
                out[index] = {
                    "step": src["step"].clone(),
                    **{m: self._moment_slice(k, lp, gp, src[m]) for m in ("exp_avg", "exp_avg_sq")},
                }
                continue
            dst = self.optimizer.state[gp]
            if not dst:  # the group has not stepped yet: moments start at zero
                dst.update(
                    step=src["step"].clone(),
                    exp_avg=torch.zeros_like(gp),
                    exp_avg_sq=torch.zeros_like(gp),
                )
            elif not torch.equal(dst["step"], src["step"]):
                raise ValueError(f"seed {k}'s optimiser is at another step than its group's")
            for m in ("exp_avg", "exp_avg_sq"):
                self._moment_slice(k, lp, gp, dst[m], source=src[m])
        return out

    def _moment_slice(self, k, lone_flat, group_flat, group_moment, source=None):
        """Seed k's part of ``group_moment`` (laid out like ``group_flat``) in the lone layout
        of ``lone_flat``; with ``source`` (lone layout), write it into the group's instead."""
        if group_flat is self.log_alpha:
            if source is not None:
                group_moment[k] = source
            return group_moment[k].clone()
        pieces = []
        offset = 0
        for mine, theirs in self._pairs(k, self.template):
            if not _is_view_of(theirs, lone_flat):
                continue
            view = _mirror(group_moment, mine, group_flat)
            n = theirs.numel()
            if source is not None:
                view.copy_(source[offset : offset + n].view(view.shape))
            pieces.append(view.reshape(-1))
            offset += n
        return torch.cat(pieces).clone()

    # -- acting --------------------------------------------------------------------------
    def seed_policy(self, k: int, env):
        """The collector's policy for seed k: its own actor, exploring with the global RNG
        (which ``seed_group`` swaps to seed k's stream around seed k's collection)."""
        return nets.squashed_gaussian_policy(SeedActor(self.actor, k), env, self.device)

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
            q_next = self._twin(self.q_target.layers(), next_obs, next_act).min(1)[0]
            y = reward + self.gamma * (1 - terminated) * (q_next - alpha[:, None] * next_logp)
        act_pi, logp = self._sample(obs, noise[:, 1])
        q_data = self._twin(self.q.layers(), obs, act)
        frozen = [(w.detach(), b.detach()) for w, b in self.q.layers()]
        q_pi = self._twin(frozen, obs, act_pi).min(1)[0]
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

    def _twin(self, layers, obs, act) -> torch.Tensor:
        """Q_{k,i}(s, a) for every seed k and twin i: [K, 2, B]."""
        x = torch.cat([obs, act], -1)
        x = x.unsqueeze(1).expand(self.k, 2, *x.shape[1:]).reshape(2 * self.k, *x.shape[1:])
        return StackedMLP.apply_layers(layers, x).view(self.k, 2, -1)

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


class SeedActor(nn.Module):
    """obs -> (loc, scale) of one member of a stacked actor (a view: it follows training)."""

    def __init__(self, stack: StackedMLP, k: int):
        super().__init__()
        self.stack, self.k = stack, k
        self.head = nets.ClampedGaussianHead()

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        layers = [(w[self.k], b[self.k, 0]) for w, b in self.stack.layers()]
        x = obs
        for i, (w, b) in enumerate(layers):
            x = torch.nn.functional.linear(x, w, b)
            if i < len(layers) - 1:
                x = torch.relu(x)
        return self.head(x)


class SeedView:
    """What one seed's loop sees of the group: its policy and its state; updates go through
    the group (``seed_group.SeedGroupLoop``), never one seed alone."""

    def __init__(self, group: SeedStackedSAC, k: int, env):
        self.group, self.k = group, k
        self.policy = group.seed_policy(k, env)

    def update(self, batch):
        raise RuntimeError("a seed of a group is updated with its group (SeedGroupLoop)")

    def state_dict(self) -> dict:
        return self.group.seed_state(self.k)

    def load_state_dict(self, state: dict) -> None:
        self.group.load_seed_state(self.k, state)


def _linears(net: nn.Module) -> list[nn.Linear]:
    return [m for m in net.modules() if isinstance(m, nn.Linear)]


def _lr(lone: FusedSAC, index: int) -> dict:
    return {"lr": lone.optimizer.param_groups[index]["lr"]}


def _is_view_of(t: torch.Tensor, flat: torch.Tensor) -> bool:
    start = flat.data_ptr()
    return start <= t.data_ptr() < start + flat.numel() * flat.element_size()


def _mirror(buffer: torch.Tensor, t: torch.Tensor, flat: torch.Tensor) -> torch.Tensor:
    """The view of ``buffer`` (laid out like ``flat``) at the place ``t`` takes in ``flat``."""
    return buffer.as_strided(t.shape, t.stride(), t.storage_offset() - flat.storage_offset())
