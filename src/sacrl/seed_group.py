"""``seeds_per_process=K``: seeds seed, seed+1, ..., seed+K-1 trained in one process.

Each seed is an ordinary off-policy run (``OffPolicyLoop``) with its own envs, collector,
replay buffer, evaluation, metrics file, checkpoints and RNG stream, in its own run folder
``seed<s>/`` under this run's folder. Only the gradient step is shared: the K seeds' SAC
or TD3 updates are one stacked update (``algos/sac_seeds.py``, ``algos/td3_seeds.py``), so
small networks keep the hardware busy. A seed's folder is what a lone run with that seed
would write (its ``config.yaml`` says ``seed: s``, ``seeds_per_process: 1``): reports group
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

import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf, open_dict

from sacrl import checkpoint as ckpt
from sacrl import status as run_status
from sacrl.algos.seed_stack import SeedStack, SeedView
from sacrl.run import make_algo, prepare_run, set_threads, start_loop
from sacrl.validate import validate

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


def _cuda_state():
    return torch.cuda.get_rng_state() if torch.cuda.is_initialized() else None


def group_seeds(cfg: DictConfig) -> list[int]:
    return [int(cfg.seed) + i for i in range(int(cfg.seeds_per_process))]


def seed_config(cfg: DictConfig, seed: int, first: bool) -> DictConfig:
    """The config of one seed's folder: the group's, as a lone run with that seed."""
    one = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    with open_dict(one):
        one.seed = seed
        one.seeds_per_process = 1
        one.resume = None
        if not first:
            one.progress = False  # one progress bar for the group: the first seed's
        wandb = (one.get("logger") or {}).get("wandb")
        if wandb is not None and wandb.get("name"):  # a grid job's name: one run per seed
            wandb.name = f"{wandb.name},seed={seed}"
    return one


class SeedGroupLoop:
    """K seed loops driven in lockstep: each collects its batch and stores it, then all
    take their updates together, then each runs its own hooks (logs, evaluation,
    checkpoints)."""

    def __init__(self, group: SeedStack, loops: list, streams: list[SeedStream], dirs):
        self.group, self.loops, self.streams, self.dirs = group, loops, streams, dirs
        self.stop_requested = lambda: False

    @property
    def counters(self):
        return self.loops[0].counters

    @property
    def sink(self):
        return self.loops[0].sink

    def run(self) -> str:
        first = self.loops[0]
        if first.counters.frames >= first.s.total_frames:
            return "done"
        start = time.perf_counter() - first.counters.wall_s
        batches = [iter(loop.collector) for loop in self.loops]
        while True:
            before = [loop.counters.frames for loop in self.loops]
            for loop, stream, source in zip(self.loops, self.streams, batches, strict=True):
                with stream.active():
                    loop._store(next(source))
            self._learn()
            wall = time.perf_counter() - start
            for loop, stream, frames in zip(self.loops, self.streams, before, strict=True):
                loop.counters.wall_s = wall
                with stream.active():
                    loop._hooks(frames)
            if first.counters.frames >= first.s.total_frames:
                return self._finish("done")
            if self.stop_requested():
                return self._finish("interrupted")

    def _learn(self) -> None:
        due = {loop.updates_due() for loop in self.loops}
        if len(due) != 1:
            raise RuntimeError(f"the seeds of a group fell out of step: updates due {due}")
        n = due.pop()
        if n == 0:
            return
        batches, noise = [], []
        for loop, stream in zip(self.loops, self.streams, strict=True):
            with stream.active():
                batches.append(loop.sample(n))
                noise.append(self.group.draw_noise(n, loop.s.batch_size))
        noise = torch.stack(noise, 1)  # [n, K, ...]: each update's noise of every seed
        for i in range(n):
            out = self.group.update([b[i] for b in batches], noise[i])  # stays on its device
            for loop, values in zip(self.loops, out, strict=True):
                loop.acc.add_update(dict(zip(self.group.keys, values, strict=True)))
        for loop in self.loops:
            loop.counters.updates += n

    def _finish(self, status: str) -> str:
        for loop, stream, folder in zip(self.loops, self.streams, self.dirs, strict=True):
            with stream.active():
                loop.save(ckpt.LAST)
            run_status.write(
                folder, status, frames=loop.counters.frames, total_frames=loop.s.total_frames
            )
        return status


@contextmanager
def opened_group(cfg: DictConfig, run_dir: str | Path) -> Iterator[SeedGroupLoop]:
    """The group of ``run_dir`` (new, or resumed from its seeds' checkpoints), ready to
    ``run()``; every seed's envs and metrics file are closed on exit, and a failure is
    recorded in every seed's ``status.json``."""
    validate(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / "config.yaml").exists():
        OmegaConf.save(cfg, run_dir / "config.yaml", resolve=True)
    seeds = group_seeds(cfg)
    dirs = [run_dir / f"seed{s}" for s in seeds]
    (run_dir / MARKER).write_text(json.dumps({"seeds": seeds, "folders": [d.name for d in dirs]}))
    set_threads(cfg.get("threads"))
    streams = [SeedStream() for _ in seeds]
    holder: dict = {}
    loops, sinks = [], []
    try:
        for k, (seed, folder, stream) in enumerate(zip(seeds, dirs, streams, strict=True)):
            one = seed_config(cfg, seed, first=k == 0)
            run_status.write(folder, "running", total_frames=int(one.total_frames), group=seeds)
            with stream.active():  # prepare_run seeds the stream with the seed, as a lone run
                folder, state, sink = prepare_run(one, folder)
                sinks.append(sink)
                factory = _seed_factory(one, k, len(seeds), holder)
                loops.append(start_loop(one, folder, sink, state, algo_factory=factory))
        yield SeedGroupLoop(holder["group"], loops, streams, dirs)
    except BaseException as err:
        for folder in dirs:
            run_status.write_failure(folder, err)
        raise
    finally:
        for loop in loops:
            loop.collector.shutdown()
        for sink in sinks:
            sink.close()


def _seed_factory(cfg: DictConfig, k: int, size: int, holder: dict):
    """``build_loop``'s algorithm for seed k: a lone algorithm (``FusedSAC``, ``FusedTD3``)
    built from the seed's stream (so it starts where a lone run of that seed starts), loaded
    into the group."""

    def make(env, device):
        lone = make_algo(cfg)(env, device=device)
        if "group" not in holder:
            with torch.random.fork_rng(devices=[]):  # the shape template draws from no stream
                holder["group"] = stacked(make_algo(cfg)(env, device=device), size)
        group = holder["group"]
        group.load_seed_state(k, lone.state_dict())
        return SeedView(group, k, env)

    return make


def stacked(lone, k: int) -> SeedStack:
    """The K-seed stacked counterpart of the lone algorithm ``lone`` (its template)."""
    from sacrl.algos.sac_fused import FusedSAC
    from sacrl.algos.sac_seeds import SeedStackedSAC
    from sacrl.algos.td3_fused import FusedTD3
    from sacrl.algos.td3_seeds import SeedStackedTD3

    for lone_cls, stack_cls in ((FusedSAC, SeedStackedSAC), (FusedTD3, SeedStackedTD3)):
        if isinstance(lone, lone_cls):
            return stack_cls(lone, k)
    raise TypeError(f"no stacked update for {type(lone).__name__} (seeds_per_process)")
