"""Environment factory: every env is a gymnasium id wrapped into TorchRL the same way.

Each family module registers its gymnasium ids under ``sacrl/`` when imported, so
``gymnasium.make("sacrl/...")`` works outside sacrl too (for example from
Stable-Baselines3) once ``import sacrl.envs`` has run.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import torch
from torchrl.data import Unbounded
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    EnvBase,
    GymEnv,
    ParallelEnv,
    RewardSum,
    StepCounter,
    TransformedEnv,
)
from torchrl.envs.batched_envs import BatchedEnvBase
from torchrl.envs.libs.gym import default_info_dict_reader

from sacrl.envs import ant as _ant  # noqa: F401
from sacrl.envs import drake_reach as _drake_reach  # noqa: F401
from sacrl.envs import reacher as _reacher  # noqa: F401  (registers sacrl/Reacher-v0)
from sacrl.envs import snapshot as _snapshot
from sacrl.envs import stairs as _stairs  # noqa: F401
from sacrl.envs import stairs_report as _stairs_report  # noqa: F401
from sacrl.envs.snapshot import gym_env  # noqa: F401  (the gymnasium env under a TorchRL one)


def plain(value: Any) -> Any:
    """OmegaConf containers -> plain Python, so gymnasium kwargs pickle and compare cleanly."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(value, (DictConfig, ListConfig)):
            return OmegaConf.to_container(value, resolve=True)
    except ImportError:  # pragma: no cover - hydra is a hard dependency
        pass
    return value


class ScalarInfoReader(default_info_dict_reader):
    """TorchRL's info reader for the scalar infos gymnasium envs return (Python bool, int,
    float): the stock reader needs numpy values. Every key is read as float32 (a bool becomes
    0/1, so its mean over episodes is a rate) with a declared spec, so check_env_specs holds."""

    def __init__(self, keys: Iterable[str]):
        keys = list(keys)
        super().__init__(keys, spec={k: Unbounded((), dtype=torch.float32) for k in keys})

    def __call__(self, info_dict: dict, tensordict):
        keys = [k for k in self.keys if k in info_dict]
        values = {k: np.asarray(info_dict[k], dtype=np.float32) for k in keys}
        return super().__call__(values, tensordict)


def make_env(
    env_cfg: Mapping[str, Any],
    seed: int,
    device: str | torch.device = "cpu",
    render_size: tuple[int, int] | None = None,
) -> TransformedEnv:
    """Build the TorchRL env described by ``env_cfg`` (``id``, ``kwargs``), seeded with ``seed``.

    Transforms: float32 observations, a step counter (episode length, truncation kept) and
    the episode return summed into ``episode_reward``. ``env_cfg.info_keys`` (a mapping
    key -> per-episode reduction) names the step infos copied into the tensordict.
    ``render_size=(width, height)`` makes the gymnasium env with ``render_mode="rgb_array"``
    (videos, see ``sacrl.video``); rendering never changes the dynamics.
    """
    kwargs = dict(plain(env_cfg.get("kwargs") or {}))
    if env_cfg.get("max_episode_steps"):
        kwargs["max_episode_steps"] = int(env_cfg["max_episode_steps"])
    if render_size is not None:
        kwargs.update(render_mode="rgb_array", width=int(render_size[0]))
        kwargs["height"] = int(render_size[1])
    base = GymEnv(env_cfg["id"], device=device, **kwargs)
    if env_cfg.get("info_keys"):
        base.set_info_dict_reader(ScalarInfoReader(env_cfg["info_keys"]))
    env = TransformedEnv(base, Compose(DoubleToFloat(), StepCounter(), RewardSum()))
    env.set_seed(int(seed))
    return env


def make_train_env(env_cfg: Mapping[str, Any], seed: int, workers: int = 1) -> EnvBase:
    """One env in this process, or a TorchRL ``ParallelEnv`` of ``workers`` copies.

    The workers are seeded by ``ParallelEnv.set_seed(seed)``: the first with ``seed``, the
    others with seeds TorchRL derives from it, so every copy runs different episodes.
    """
    if workers <= 1:
        return make_env(env_cfg, seed=seed, device="cpu")
    build = functools.partial(make_env, plain(env_cfg), seed=seed, device="cpu")
    env = ParallelEnv(int(workers), build)
    env.set_seed(int(seed))
    return env


def call_unwrapped(env: EnvBase, method: str, *args: Any) -> list:
    """Call ``method`` of the gymnasium env under ``env``, or of every ParallelEnv worker's.

    Gymnasium 1.x wrappers forward no attributes, so the call goes to ``.unwrapped``.
    TorchRL forwards the attribute ``unwrapped`` from ``TransformedEnv`` to ``GymEnv`` to the
    gymnasium env, and a ``ParallelEnv`` sends an attribute chain it does not know to each
    worker, calls it there and returns the list of results (one per worker).
    """
    if isinstance(env, BatchedEnvBase):
        if env.is_closed:
            env.start()
        return getattr(env.unwrapped, method)(*args)
    return [getattr(env.unwrapped, method)(*args)]


def capture(env: EnvBase) -> dict | None:
    """The running episode of ``env`` for an exact resume (see ``snapshot``); None for worker
    processes, whose resume starts new episodes."""
    return None if isinstance(env, BatchedEnvBase) else _snapshot.snapshot(env)


def restore(env: EnvBase, state: dict | None) -> bool:
    """Put back what ``capture`` took; False when there was nothing to restore."""
    if state is None or isinstance(env, BatchedEnvBase):
        return False
    _snapshot.restore(env, state)
    return True
