"""What the native algorithms (``sac.py``, ``td3.py``, ``sac_v.py``) share: K >= 1 seeds
trained in lockstep as one update, each seed's state in a lone run's format.

The interface the off-policy loop drives (a lone run is K = 1):

    policy(k)                        seed k's acting module, for its collector
    draw_noise(updates, batch_size)  one seed's noise for that many updates, from the global
                                     RNG: the loop swaps in that seed's stream around it
    update(batches, noise)           one step of every seed (batches[k], noise[k] are seed
                                     k's); a TensorDict [K] of each seed's losses
    seed_state(k)                    seed k alone, as a lone run saves it: it resumes, loads
    load_seed_state(k, state)        in ``sacrl.evaluate`` and serves as ``init_from``

Every parameter belongs to one seed, so a seed's gradients, Adam moments and targets are
what its own losses give, whatever the other seeds hold; the update draws no random numbers
itself (its noise comes in, drawn in each seed's stream), so a seed's numbers do not depend
on the seeds beside it.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase

from sacrl.algos.policies import act_dim, action_bounds, obs_dim
from sacrl.algos.stack import Flat, StackedMLP

MOMENTS = ("exp_avg", "exp_avg_sq")


class SeedAlgo:
    """Base of the native algorithms: ``state_parts`` and ``optimizers`` name, in a lone
    state's order, the tensors and optimisers a seed's state holds."""

    keys: tuple[str, ...] = ()  # what ``update`` reports, in this order
    noise_draws = 1  # N(0, I) draws of [batch, action] per update

    def __init__(self, env, seeds: int, device):
        self.seeds, self.device = int(seeds), torch.device(device)
        self.obs_dim, self.act_dim = obs_dim(env), act_dim(env)
        self.low, self.high = action_bounds(env, self.device)
        self.state_parts: dict[str, Flat] = {}
        self.optimizers: dict[str, tuple[torch.optim.Adam, list[Flat]]] = {}

    def mlp(self, sizes: Sequence[int], **kwargs) -> StackedMLP:
        return StackedMLP(self.seeds, sizes, self.device, **kwargs)

    def adam(self, key: str, groups: list[tuple[Flat, float]]) -> torch.optim.Adam:
        """One fused Adam, a param group per flat buffer (the lone state's ``key``)."""
        opt = torch.optim.Adam([{"params": [f.data], "lr": lr} for f, lr in groups], fused=True)
        self.optimizers[key] = (opt, [f for f, _ in groups])
        return opt

    def draw_noise(self, updates: int, batch_size: int) -> torch.Tensor:
        """[updates, draws, B, act] from the global RNG, on the CPU whatever the device: one
        draw per action batch, in the order the update uses them (one larger draw would
        give other numbers: torch fills blocks of 16 differently)."""
        n = self.noise_draws * updates
        draws = [torch.randn(batch_size, self.act_dim) for _ in range(n)]
        return torch.stack(draws).view(updates, self.noise_draws, batch_size, self.act_dim)

    def update(self, batches: Sequence[TensorDictBase], noise: Sequence) -> TensorDictBase:
        """One step of every seed; a TensorDict [K] of each seed's ``keys``."""
        seeds = [unpack(b, self.device) for b in batches]
        tensors = [_stack(parts) for parts in zip(*seeds, strict=True)]
        values = self.step(*tensors, _stack(noise).to(self.device))
        return TensorDict(dict(zip(self.keys, values.unbind(-1), strict=True)), [self.seeds])

    def step(self, obs, act, reward, next_obs, terminated, noise) -> torch.Tensor:
        """The update on [K, ...] tensors: [K, len(keys)]."""
        raise NotImplementedError

    def policy(self, k: int):
        raise NotImplementedError

    def joint_step(self, tensors, terms, target: StackedMLP, online: StackedMLP) -> torch.Tensor:
        """``self.losses(*tensors)``, then one backward of ``terms`` and one fused Adam step
        (``self.optimizer``) for every network of every seed, and the Polyak step of
        ``target`` towards ``online`` (one ``lerp_``): each seed's ``keys``, [K, n]."""
        out = self.losses(*tensors)
        torch._foreach_zero_(self.grads)  # in place: the parameters' grads are views
        sum(out[term] for term in terms).sum().backward()
        adam_step(self.optimizer)
        with torch.no_grad():
            target.flat.data.lerp_(online.flat.data, self.tau)
        return torch.stack([out[key].detach() for key in self.keys], -1)

    def seed_state(self, k: int) -> dict:
        state = {key: part.seed_state(k) for key, part in self.state_parts.items()}
        for key, (opt, flats) in self.optimizers.items():
            state[key] = adam_seed_state(opt, flats, k)
        return state

    def load_seed_state(self, k: int, state: dict) -> None:
        for key, part in self.state_parts.items():
            part.load_seed_state(k, state[key])
        for key, (opt, flats) in self.optimizers.items():
            load_adam_seed_state(opt, flats, k, state[key], replace=self.seeds == 1)


def adam_step(opt: torch.optim.Adam) -> None:
    """``opt.step()`` of a ``SeedAlgo.adam`` (fused, one flat buffer a group, no AMSGrad,
    grad scaling or decoupled weight decay): the same fused kernel call per group with the
    same arguments, so the same numbers, without ``Optimizer.step``'s bookkeeping around it
    (about 0.3 ms a step on the 2-core hosts, 3-4% of an update). Its state is the
    optimiser's own, initialised as Adam initialises it, so checkpoints are unchanged."""
    with torch.no_grad():
        for group in opt.param_groups:
            (param,) = group["params"]
            state = opt.state[param]
            if not state:
                state["step"] = torch.zeros((), dtype=torch.float32, device=param.device)
                for m in MOMENTS:
                    state[m] = torch.zeros_like(param, memory_format=torch.preserve_format)
            state["step"].add_(1)
            beta1, beta2 = group["betas"]
            torch._fused_adam_(
                [param], [param.grad], [state["exp_avg"]], [state["exp_avg_sq"]], [],
                [state["step"]], amsgrad=False, lr=group["lr"], beta1=beta1, beta2=beta2,
                weight_decay=group["weight_decay"], eps=group["eps"], maximize=False,
                grad_scale=None, found_inf=None,
            )  # fmt: skip


def adam_seed_state(opt: torch.optim.Adam, flats: list[Flat], k: int) -> dict:
    """Seed k's part of ``opt`` (a param group per flat buffer) as a lone run's
    ``optimizer.state_dict()``."""
    state = {}
    for index, flat in enumerate(flats):
        own = opt.state.get(flat.data)
        if own:
            moments = {m: flat.seed_flat(own[m], k) for m in MOMENTS}
            state[index] = {"step": own["step"].clone(), **moments}
    return {"state": state, "param_groups": copy.deepcopy(opt.state_dict()["param_groups"])}


def load_adam_seed_state(opt, flats: list[Flat], k: int, lone: dict, replace: bool) -> None:
    """Set seed k's moments from a lone run's ``optimizer.state_dict()``. The seeds share
    Adam's step count (they step in lockstep); ``replace``: a lone algorithm's state is
    replaced whole. The learning rates stay this algorithm's (the config's)."""
    groups = lone["param_groups"]
    if len(groups) != len(flats):
        raise ValueError(
            f"the state's optimizer has {len(groups)} parameter groups, this one {len(flats)}"
        )
    for group, flat in zip(groups, flats, strict=True):
        src = lone["state"].get(group["params"][0])
        if not src:
            continue
        dst = opt.state[flat.data]
        step = src["step"].to(flat.data.device, torch.float32)
        if replace or not dst:
            dst.update(step=step.clone(), **{m: torch.zeros_like(flat.data) for m in MOMENTS})
        elif not torch.equal(dst["step"], step):
            raise ValueError(f"seed {k}'s optimizer is at step {step}, its group's {dst['step']}")
        for m in MOMENTS:
            flat.load_seed_flat(dst[m], k, src[m].to(flat.data.device))


def unpack(batch: TensorDictBase, device) -> tuple[torch.Tensor, ...]:
    """(obs, action, reward, next_obs, terminated) as plain tensors on ``device``."""
    nxt = batch.get("next")
    return (
        batch.get("observation").to(device),
        batch.get("action").to(device),
        nxt.get("reward").squeeze(-1).to(device),
        nxt.get("observation").to(device),
        nxt.get("terminated").squeeze(-1).to(device, torch.float32),
    )


def _stack(parts: Sequence[torch.Tensor]) -> torch.Tensor:
    """The seeds' tensors along a leading seed axis (a view for one seed)."""
    return parts[0].unsqueeze(0) if len(parts) == 1 else torch.stack(list(parts))
