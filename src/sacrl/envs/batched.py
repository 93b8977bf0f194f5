"""Envs whose step is written for a batch: ``step`` is ``step_many`` on one env.

An env class that mixes in ``StepsMany`` defines ``step_many(envs, actions)``: one step of
each env in ``envs``, returning observations, rewards, terminations and info terms as arrays
with one row per env (the physics per env, the rest once for the batch). ES's lockstep
rollouts call it on a batch of members (``loops/evolution/population.py``), the evaluation
on its episodes side by side (``sacrl.evaluation``); everything else calls ``step``, which is
the same function on a batch of one, so the env has one definition of its step.

A batch's physics can run on several threads (``set_physics_threads``; a run sets it to its
``threads``): MuJoCo's ``mj_step`` releases Python's lock, so the envs of a batch step side by
side, each on its own data, to the same numbers as one after another.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_threads = 1
_pool: tuple[int, ThreadPoolExecutor] | None = None  # (the process that made it, the pool)


def set_physics_threads(threads: int) -> None:
    """How many threads ``each_env`` spreads a batch's physics over (1: the calling one)."""
    global _threads
    if int(threads) < 1:
        raise ValueError(f"physics threads must be >= 1, got {threads}")
    _threads = int(threads)


def physics_threads() -> int:
    return _threads


def each_env(n: int, step: Callable[[int], None]) -> None:
    """``step(i)`` for i in 0..n-1, in ``physics_threads()`` contiguous parts side by side
    (the calling thread takes the first). ``step(i)`` must touch only env i and row i of
    its outputs. Bench: 10 Ant envs' steps took 1.46 ms on 2 threads against 2.82 ms on
    one (2-core EPYC, quiet)."""
    parts = min(_threads, n)
    if parts < 2:
        for i in range(n):
            step(i)
        return
    bounds = [n * k // parts for k in range(parts + 1)]

    def run(k: int) -> None:
        for i in range(bounds[k], bounds[k + 1]):
            step(i)

    futures = [_executor().submit(run, k) for k in range(1, parts)]
    run(0)
    for future in futures:
        future.result()


def _executor() -> ThreadPoolExecutor:
    """The pool of helper threads, made again in a forked child (threads do not survive a
    fork) and when ``_threads`` grew."""
    global _pool
    if _pool is None or _pool[0] != os.getpid() or _pool[1]._max_workers < _threads - 1:
        _pool = (os.getpid(), ThreadPoolExecutor(_threads - 1, "sacrl-physics"))
    return _pool[1]


def row(info: dict[str, np.ndarray], i: int = 0) -> dict:
    """Env ``i``'s values of a batch's info: Python floats, ints and bools."""
    return {key: values[i].item() for key, values in info.items()}


class StepsMany:
    """Mixin for a MuJoCo env class with a ``step_many``: gymnasium's ``step`` from it."""

    def step(self, action):
        if np.shape(action) != (self.model.nu,):
            raise ValueError(f"action shape {np.shape(action)}, expected ({self.model.nu},)")
        obs, reward, terminated, info = type(self).step_many([self], np.asarray(action)[None])
        if self.render_mode == "human":
            self.render()
        return obs[0], reward[0].item(), bool(terminated[0]), False, row(info)


def batched_step(env_cls: type):
    """The env class's ``step_many(envs, actions)`` if the ``step`` in use is ``StepsMany``'s
    (``step_many`` on one env), else None: a subclass that overrides ``step`` keeps its step."""
    owner = next(c for c in env_cls.__mro__ if "step" in vars(c))
    return env_cls.step_many if owner is StepsMany else None
