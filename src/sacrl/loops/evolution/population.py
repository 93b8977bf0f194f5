"""Population evaluation for ES: the members of a generation rolled out in lockstep.

Each worker owns the gymnasium envs of a slice of the population (the registered ``sacrl/``
or gymnasium ids, so every env has one definition and one reward). Its members step
together: one batched matmul per layer over the members' stacked parameters, then one
``step_many`` call for the live members where the env class has one (Reacher, Ant, stairs: the
physics per member, observation and reward once for the batch), else one ``step`` per live
member; a member whose episode ended is masked out. The hot path calls the
unwrapped env (the time limit is counted here) and skips TorchRL's wrapper, about 4x the cost
of a raw step on Ant (bench/results/es_throughput.md).

Backends: ``InProcess`` (one worker, this process), ``ProcessPool`` (worker processes) and
``RayPool`` (Ray actors, local or a cluster). All send theta and seeds out and get returns and
observation sums back per member, merged in member order, so the update is the same whatever
the backend and the number of workers.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from sacrl.algos.es import Generation, PolicySpec, normalise
from sacrl.envs.batched import batched_step
from sacrl.errors import MissingDependency
from sacrl.signals import die_with_parent

_REDUCE = {"max": np.fmax, "min": np.fmin}


@dataclass
class Result:
    """Per-member outcomes, in member order."""

    returns: np.ndarray  # [n] float64
    lengths: np.ndarray  # [n] int64
    obs_sum: np.ndarray  # [n, obs] float64: sum over the member's steps
    obs_sumsq: np.ndarray
    infos: dict[str, np.ndarray] = field(default_factory=dict)  # env.info_keys, per episode

    @staticmethod
    def cat(parts: list[Result]) -> Result:
        keys = parts[0].infos.keys()
        return Result(
            np.concatenate([p.returns for p in parts]),
            np.concatenate([p.lengths for p in parts]),
            np.concatenate([p.obs_sum for p in parts]),
            np.concatenate([p.obs_sumsq for p in parts]),
            {k: np.concatenate([p.infos[k] for p in parts]) for k in keys},
        )


def make_gym_env(env_cfg: Mapping[str, Any]) -> gym.Env:
    import sacrl.envs  # noqa: F401  (registers the sacrl/ ids)

    return gym.make(env_cfg["id"], **dict(env_cfg.get("kwargs") or {}))


def episode_limit(env: gym.Env, env_cfg: Mapping[str, Any]) -> int:
    limit = env_cfg.get("max_episode_steps") or (env.spec and env.spec.max_episode_steps)
    return int(limit or 1000)


class SliceWorker:
    """The envs of one slice of the population, rolled out in lockstep batches."""

    def __init__(self, env_cfg: Mapping[str, Any], spec: PolicySpec, batch_size: int | None):
        self.env_cfg, self.spec, self.batch_size = dict(env_cfg), spec, batch_size
        self.info_keys = dict(env_cfg.get("info_keys") or {})
        self.envs: list[gym.Env] = []

    def _envs(self, n: int) -> list[gym.Env]:
        while len(self.envs) < n:
            self.envs.append(make_gym_env(self.env_cfg))
        return self.envs[:n]

    def run(self, gen: Generation, members: range) -> Result:
        if not len(members):
            empty = np.zeros((0, self.spec.obs_dim))
            return Result(np.zeros(0), np.zeros(0, np.int64), empty, empty.copy(),
                          {k: np.zeros(0) for k in self.info_keys})  # fmt: skip
        size = self.batch_size or len(members)
        parts = [self._batch(gen, members[i : i + size]) for i in range(0, len(members), size)]
        return Result.cat(parts)

    def _batch(self, gen: Generation, members: range) -> Result:
        n, spec = len(members), self.spec
        envs = self._envs(n)
        layers = spec.layers(np.stack([gen.params(i) for i in members]))
        obs = np.stack(
            [env.reset(seed=gen.env_seed(i))[0] for env, i in zip(envs, members, strict=True)]
        )
        step = self._stepper([env.unwrapped for env in envs])
        limit = episode_limit(envs[0], self.env_cfg)
        out = Result(np.zeros(n), np.zeros(n, np.int64), np.zeros(obs.shape), np.zeros(obs.shape))
        out.infos = {k: np.full(n, np.nan) for k in self.info_keys}
        alive = np.ones(n, dtype=bool)
        for _ in range(limit):
            live = np.flatnonzero(alive)
            out.obs_sum[live] += obs[live]  # the states the policy acts on (Sec. 2.2)
            out.obs_sumsq[live] += obs[live] ** 2
            actions = spec.act(layers, normalise(obs, gen.obs_mean, gen.obs_std))
            step(live, actions, obs, out, alive)
            out.lengths[live] += 1
            if not alive.any():
                break
        return out

    def _stepper(self, envs: list[gym.Env]):
        """step(live, actions, obs, out, alive): one step of the live members (unwrapped
        envs: the time limit is counted by the caller), writing their observations, adding
        their rewards and infos, and clearing ``alive`` where an episode terminated. An env
        class with ``step_many`` (Reacher, Ant, stairs) steps the whole batch in one call; others
        step member by member."""
        many = batched_step(type(envs[0]))

        def each(live, actions, obs, out, alive):
            for b in live:
                obs[b], reward, terminated, _, info = envs[b].step(actions[b])
                out.returns[b] += reward
                self._info(out.infos, b, info)
                if terminated:
                    alive[b] = False

        def batched(live, actions, obs, out, alive):
            obs[live], rewards, terminated, info = many([envs[b] for b in live], actions[live])
            out.returns[live] += rewards
            self._info_many(out.infos, live, info)
            alive[live[terminated]] = False

        return each if many is None else batched

    def _info(self, infos: dict[str, np.ndarray], b: int, info: dict) -> None:
        for key, how in self.info_keys.items():
            if key in info:
                value = float(info[key])
                infos[key][b] = value if how == "last" else _REDUCE[how](infos[key][b], value)

    def _info_many(self, infos: dict[str, np.ndarray], live: np.ndarray, info: dict) -> None:
        for key, how in self.info_keys.items():
            if key in info:
                value = info[key]
                infos[key][live] = value if how == "last" else _REDUCE[how](infos[key][live], value)

    def close(self) -> None:
        for env in self.envs:
            env.close()


def slices(n: int, parts: int) -> list[range]:
    """Contiguous, nearly equal slices of range(n)."""
    edges = np.linspace(0, n, parts + 1).round().astype(int)
    return [range(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


class InProcess:
    """One worker in this process (tests, and machines with one core)."""

    def __init__(self, env_cfg, spec, batch_size=None):
        self.worker = SliceWorker(env_cfg, spec, batch_size)

    def evaluate(self, gen: Generation) -> Result:
        return self.worker.run(gen, range(gen.size))

    def close(self) -> None:
        self.worker.close()


def _serve(conn, env_cfg, spec, batch_size, parent_pid) -> None:
    die_with_parent(parent_pid)
    # Ctrl-C reaches the whole process group: the parent finishes the generation and stops
    # (GracefulStop), so its workers must not die of it mid-generation.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    worker = SliceWorker(env_cfg, spec, batch_size)
    try:
        while (msg := conn.recv()) is not None:
            try:
                conn.send(("ok", worker.run(*msg)))
            except Exception:  # noqa: BLE001 - the parent raises it with the traceback
                conn.send(("error", traceback.format_exc()))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        worker.close()


class ProcessPool:
    """``workers`` processes, each owning a contiguous slice of every generation."""

    def __init__(self, env_cfg, spec, workers: int, batch_size=None, start_method=None):
        ctx = mp.get_context(
            start_method or ("fork" if "fork" in mp.get_all_start_methods() else None)
        )
        self.conns, self.procs = [], []
        for _ in range(workers):
            parent, child = ctx.Pipe()
            args = (child, dict(env_cfg), spec, batch_size, os.getpid())
            proc = ctx.Process(target=_serve, args=args)
            proc.daemon = True
            proc.start()
            child.close()
            self.conns.append(parent)
            self.procs.append(proc)

    def evaluate(self, gen: Generation) -> Result:
        parts = slices(gen.size, len(self.conns))
        for conn, members in zip(self.conns, parts, strict=True):
            conn.send((gen, members))
        results = []
        for conn in self.conns:
            status, value = conn.recv()
            if status == "error":
                raise RuntimeError(f"an ES worker failed:\n{value}")
            results.append(value)
        return Result.cat(results)

    def close(self) -> None:
        for conn in self.conns:
            try:
                conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for proc in self.procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()


class RayPool:
    """``workers`` Ray actors (``address=None``: a local Ray; else the cluster there)."""

    def __init__(self, env_cfg, spec, workers: int, batch_size=None, address=None):
        try:
            import ray
        except ImportError as err:
            raise MissingDependency(
                "algo.backend=ray needs the ray package: pip install ray "
                "(in a sacrl checkout: pip install -e '.[ray]')"
            ) from err
        self.ray, self.owns_ray = ray, not ray.is_initialized()
        if self.owns_ray:
            local = {"num_cpus": workers} if address is None else {}
            ray.init(address=address, include_dashboard=False, log_to_driver=False, **local)
        actor = ray.remote(num_cpus=1)(SliceWorker)
        self.actors = [actor.remote(dict(env_cfg), spec, batch_size) for _ in range(workers)]

    def evaluate(self, gen: Generation) -> Result:
        ref = self.ray.put(gen)  # theta and seeds out, once for every actor
        parts = slices(gen.size, len(self.actors))
        futures = [a.run.remote(ref, m) for a, m in zip(self.actors, parts, strict=True)]
        return Result.cat(self.ray.get(futures))

    def close(self) -> None:
        for actor in self.actors:
            self.ray.kill(actor)
        if self.owns_ray:
            self.ray.shutdown()


def make_pool(env_cfg, spec, backend: str, workers: int, batch_size=None, address=None):
    if backend == "ray":
        return RayPool(env_cfg, spec, workers, batch_size, address)
    if workers <= 1:
        return InProcess(env_cfg, spec, batch_size)
    return ProcessPool(env_cfg, spec, workers, batch_size)
