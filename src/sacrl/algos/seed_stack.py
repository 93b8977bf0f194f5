"""What every K-seed stacked update shares (``seeds_per_process=K``, issue 8): each seed's
state converted to and from a lone algorithm's state, Adam's moments included.

A stacked algorithm (``sac_seeds.SeedStackedSAC``, ``td3_seeds.SeedStackedTD3``) holds the
networks of K seeds as members of ``StackedMLP`` stacks, in flat buffers with one fused Adam
each, as its lone counterpart (``FusedSAC``, ``FusedTD3``) does for one seed. It names, for
seed k, every (its slice, the lone parameter) pair (``_pairs``) and its optimisers against
the lone ones (``_optimizers``); from those this class converts seed k's state both ways, so
a seed's checkpoint is an ordinary one: it resumes alone, loads in ``sacrl.evaluate`` and
serves as ``init_from``. Every parameter belongs to one seed, so a seed's gradients, Adam
moments and targets are what its own losses give, whatever the other seeds hold.
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from sacrl.algos.stacked import StackedMLP


class SeedStack:
    """Base of the K-seed stacked algorithms: ``template`` is a lone algorithm with the
    same settings and shapes (every state conversion goes through it)."""

    def __init__(self, template, k: int):
        self.template, self.k = template, k
        self.device = template.device

    # -- what a subclass names ------------------------------------------------------------
    def _pairs(self, k: int, lone) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(stacked slice of seed k, the lone parameter it corresponds to), every network."""
        raise NotImplementedError

    def _optimizers(self) -> dict[str, tuple[torch.optim.Optimizer, torch.optim.Optimizer]]:
        """The lone state's optimiser key -> (the lone optimiser, the group's)."""
        raise NotImplementedError

    def _extra_to_lone(self, k: int, lone) -> None:
        """Copy seed k's non-parameter state (counters, last losses) onto ``lone``."""

    def _extra_from_lone(self, k: int, lone) -> None:
        """Take seed k's non-parameter state from ``lone``."""

    # -- what the stacked updates share -----------------------------------------------------
    def twin(self, layers, obs, act) -> torch.Tensor:
        """Q_{k,i}(s, a) of twin stack ``layers`` (2K members) for every seed k and twin i,
        with obs and act [K, B, ...]: [K, 2, B]."""
        x = torch.cat([obs, act], -1)
        x = x.unsqueeze(1).expand(self.k, 2, *x.shape[1:]).reshape(2 * self.k, *x.shape[1:])
        return StackedMLP.apply_layers(layers, x).view(self.k, 2, -1)

    # -- the conversions ------------------------------------------------------------------
    def seed_state(self, k: int) -> dict:
        """Seed k's state in the lone algorithm's format (fresh tensors)."""
        lone = self.template
        with torch.no_grad():
            for mine, theirs in self._pairs(k, lone):
                theirs.copy_(mine.reshape(theirs.shape))
        self._extra_to_lone(k, lone)
        state = lone.state_dict()
        optimizers = {
            key: {
                "state": self._moments(k, lone_opt, group_opt, to_lone=True),
                "param_groups": copy.deepcopy(state.pop(key)["param_groups"]),
            }
            for key, (lone_opt, group_opt) in self._optimizers().items()
        }
        return {**copy.deepcopy(state), **optimizers}

    def load_seed_state(self, k: int, state: dict) -> None:
        """Set seed k from a lone algorithm's state (a checkpoint or an ``init_from``)."""
        lone = self.template
        lone.load_state_dict(state)
        with torch.no_grad():
            for mine, theirs in self._pairs(k, lone):
                mine.copy_(theirs.reshape(mine.shape))
        self._extra_from_lone(k, lone)
        for lone_opt, group_opt in self._optimizers().values():
            self._moments(k, lone_opt, group_opt, to_lone=False)

    def _moments(self, k: int, lone_opt, group_opt, to_lone: bool) -> dict:
        """Adam's moments of seed k, copied out to (or in from) the lone optimiser's state.

        The lone and the group optimisers list their flat buffers in the same order, and
        each buffer's moments are laid out like the buffer itself, so seed k's part of a
        moment is found through the same views as its parameters."""
        lone_params = [g["params"][0] for g in lone_opt.param_groups]
        group_params = [g["params"][0] for g in group_opt.param_groups]
        out = {}
        for index, (lp, gp) in enumerate(zip(lone_params, group_params, strict=True)):
            src = group_opt.state.get(gp) if to_lone else lone_opt.state.get(lp)
            if not src:
                continue
            if to_lone:
                out[index] = {
                    "step": src["step"].clone(),
                    **{m: self._moment_slice(k, lp, gp, src[m]) for m in ("exp_avg", "exp_avg_sq")},
                }
                continue
            dst = group_opt.state[gp]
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
        """Seed k's part of ``group_moment`` (laid out like ``group_flat``) in the layout of
        ``lone_flat``; with ``source`` (lone layout), write it into the group's instead."""
        out = torch.zeros_like(lone_flat).reshape(-1)
        source = source.reshape(-1) if source is not None else None
        for mine, theirs in self._pairs(k, self.template):
            if not _is_view_of(theirs, lone_flat):
                continue
            view = _mirror(group_moment, mine, group_flat)
            start = theirs.storage_offset() - lone_flat.storage_offset()
            part = slice(start, start + theirs.numel())
            if source is not None:
                view.copy_(source[part].view(view.shape))
            out[part] = view.reshape(-1)
        return out.view(lone_flat.shape)


class StackMember(nn.Module):
    """obs -> the output of member k of a ``StackedMLP`` (a view: it follows training)."""

    def __init__(self, stack: StackedMLP, k: int):
        super().__init__()
        self.stack, self.k = stack, k

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        *hidden, (w_out, b_out) = [(w[self.k], b[self.k, 0]) for w, b in self.stack.layers()]
        x = obs
        for w, b in hidden:
            x = torch.relu(nn.functional.linear(x, w, b))
        return nn.functional.linear(x, w_out, b_out)


class SeedView:
    """What one seed's loop sees of the group: its policy and its state; updates go through
    the group (``seed_group.SeedGroupLoop``), never one seed alone."""

    def __init__(self, group: SeedStack, k: int, env):
        self.group, self.k = group, k
        self.policy = group.seed_policy(k, env)

    def update(self, batch):
        raise RuntimeError("a seed of a group is updated with its group (SeedGroupLoop)")

    def state_dict(self) -> dict:
        return self.group.seed_state(self.k)

    def load_state_dict(self, state: dict) -> None:
        self.group.load_seed_state(self.k, state)


def linears(net: nn.Module) -> list[nn.Linear]:
    return [m for m in net.modules() if isinstance(m, nn.Linear)]


def linear_pairs(stack: StackedMLP, net: nn.Module, k: int) -> list:
    """(member k's weight and bias in ``stack``, the lone Linear's) for each layer of ``net``."""
    pairs = []
    for j, lin in enumerate(linears(net)):
        pairs += [(stack.weights[j][k], lin.weight), (stack.biases[j][k, 0], lin.bias)]
    return pairs


def twin_pairs(stack: StackedMLP, lone: StackedMLP, k: int) -> list:
    """(members 2k, 2k+1 of ``stack``, the lone twin stack's tensor) for each tensor."""
    pairs = []
    for group, own in ((stack.weights, lone.weights), (stack.biases, lone.biases)):
        pairs += [(g[2 * k : 2 * k + 2], p) for g, p in zip(group, own, strict=True)]
    return pairs


def _is_view_of(t: torch.Tensor, flat: torch.Tensor) -> bool:
    start = flat.data_ptr()
    return start <= t.data_ptr() < start + flat.numel() * flat.element_size()


def _mirror(buffer: torch.Tensor, t: torch.Tensor, flat: torch.Tensor) -> torch.Tensor:
    """The view of ``buffer`` (laid out like ``flat``) at the place ``t`` takes in ``flat``."""
    return buffer.as_strided(t.shape, t.stride(), t.storage_offset() - flat.storage_offset())
