"""``runtime.seeds_per_process=K``: seeds seed, seed+1, ..., seed+K-1 trained in one process.

Each seed is a lane of the off-policy loop with its own envs, collector, replay buffer,
evaluation, metrics file, checkpoints and RNG stream, in its own run folder ``seed<s>/``
under this run's folder. Only the gradient step is shared: the algorithm trains all K seeds
in one stacked update (``algos/base.py``; a lone run is K = 1), so small networks keep the
hardware busy. A seed's folder is what a lone run with that seed
would write (its ``config.yaml`` says ``seed: s``, ``runtime.seeds_per_process: 1``): reports group
it like any run, ``sacrl.evaluate`` reads it, and it resumes alone too.

RNG: every draw a seed makes (network initialisation, random warm-up actions, exploration
noise, replay sampling, the update's noise) comes from that seed's own stream. Streams are
the global generators, swapped in around each seed's share of the work (``SeedStream``), so
TorchRL's collector and replay buffer need no generator arguments. A seed's results thus
depend on its seed and on K, not on which seeds share its process (tested).

The group's folder holds the group's ``config.yaml`` (for ``resume=``), ``status.json`` and
``seed_group.json``, which tells reports to look inside it instead of treating it as a run.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager, nullcontext

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf, open_dict

from sacrl import checkpoint as ckpt
from sacrl.algos import SeedView

MARKER = "seed_group.json"


class SeedStream:
    """One seed's RNG state (torch, numpy, python; CUDA's too once CUDA is in use),
    swapped into the global generators while that seed works."""

    def __init__(self):
        self.state = ckpt.rng_state()
        self.cuda = None

    @contextmanager
    def active(self) -> Iterator[None]:
        outer = ckpt.rng_state()
        outer_cuda = _cuda_state()
        ckpt.set_rng_state(self.state)
        if self.cuda is not None:
            torch.cuda.set_rng_state(self.cuda)
        try:
            yield
        finally:
            self.state, self.cuda = ckpt.rng_state(), _cuda_state()
            ckpt.set_rng_state(outer)
            if outer_cuda is not None:
                torch.cuda.set_rng_state(outer_cuda)


class _NoStream:
    """A lone run's stream: the global generators as they are."""

    def active(self):
        return nullcontext()


NO_STREAM = _NoStream()


def make_algo(cfg: DictConfig):
    """env, device -> the algorithm of ``cfg.algo``."""
    return instantiate(cfg.algo, _convert_="all")


def _cuda_state():
    return torch.cuda.get_rng_state() if torch.cuda.is_initialized() else None


def group_seeds(cfg: DictConfig) -> list[int]:
    return [int(cfg.seed) + i for i in range(int(cfg.runtime.seeds_per_process))]


def seed_config(cfg: DictConfig, seed: int, first: bool) -> DictConfig:
    """The config of one seed's folder: the group's, as a lone run with that seed."""
    one = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    with open_dict(one):
        one.seed = seed
        one.runtime.seeds_per_process = 1
        one.resume = None
        if not first:
            one.progress = False  # one progress bar for the group: the first seed's
        wandb = (one.get("logger") or {}).get("wandb")
        if wandb is not None and wandb.get("name"):  # a grid job's name: one run per seed
            wandb.name = f"{wandb.name},seed={seed}"
    return one


def seed_factory(cfg: DictConfig, k: int, size: int, holder: dict):
    """env, device -> seed k's view of the algorithm that trains all ``size`` seeds (made
    once, in ``holder``). Seed k starts where a lone run of its seed starts: from an
    algorithm of one seed built in seed k's stream, loaded into the group."""

    def make(env, device):
        if "group" not in holder:
            with torch.random.fork_rng(devices=_cuda_devices(device)):  # draws from no stream
                holder["group"] = make_algo(cfg)(env, device=device, seeds=size)
        group = holder["group"]
        group.load_seed_state(k, make_algo(cfg)(env, device=device, seeds=1).seed_state(0))
        return SeedView(group, k)

    return make


def _cuda_devices(device) -> list:
    device = torch.device(device)
    return [device] if device.type == "cuda" else []
