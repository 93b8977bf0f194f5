"""Environment factory: every env is a gymnasium id wrapped into TorchRL the same way.

Each family module registers its gymnasium ids under ``sacrl/`` when imported, so
``gymnasium.make("sacrl/...")`` works outside sacrl too (for example from
Stable-Baselines3) once ``import sacrl.envs`` has run.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torchrl.envs import Compose, DoubleToFloat, GymEnv, RewardSum, StepCounter, TransformedEnv

from sacrl.envs import ant as _ant  # noqa: F401
from sacrl.envs import drake_reach as _drake_reach  # noqa: F401
from sacrl.envs import reacher as _reacher  # noqa: F401  (registers sacrl/Reacher-v0)
from sacrl.envs import stairs as _stairs  # noqa: F401


def _plain(value: Any) -> Any:
    """OmegaConf containers -> plain Python, so gymnasium kwargs pickle and compare cleanly."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(value, (DictConfig, ListConfig)):
            return OmegaConf.to_container(value, resolve=True)
    except ImportError:  # pragma: no cover - hydra is a hard dependency
        pass
    return value


def make_env(
    env_cfg: Mapping[str, Any], seed: int, device: str | torch.device = "cpu"
) -> TransformedEnv:
    """Build the TorchRL env described by ``env_cfg`` (``id``, ``kwargs``), seeded with ``seed``.

    Transforms: float32 observations, a step counter (episode length, truncation kept) and
    the episode return summed into ``episode_reward``.
    """
    kwargs = dict(_plain(env_cfg.get("kwargs") or {}))
    if env_cfg.get("max_episode_steps"):
        kwargs["max_episode_steps"] = int(env_cfg["max_episode_steps"])
    base = GymEnv(env_cfg["id"], device=device, **kwargs)
    env = TransformedEnv(base, Compose(DoubleToFloat(), StepCounter(), RewardSum()))
    env.set_seed(int(seed))
    return env
