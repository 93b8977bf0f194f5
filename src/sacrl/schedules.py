"""Env changes at a frame or episode count of training: the leg-disable schedule.

The loop only knows the hook protocol below (``due``, ``apply``, ``columns``, state); it
evaluates right before and right after ``apply``. What changes, and in which envs, is
decided here, from the env config (``env.disable_at``).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

from torchrl.envs.batched_envs import BatchedEnvBase

from sacrl.envs import call_unwrapped, plain
from sacrl.envs.ant import LEGS, validate_legs
from sacrl.errors import ConfigError

log = logging.getLogger("sacrl")


class EnvSwitch(Protocol):
    def due(self, frames: int, episodes: int) -> bool: ...
    def apply(self) -> None: ...
    def columns(self) -> dict[str, Any]: ...  # written on every metrics row
    def state_dict(self) -> dict: ...
    def load_state_dict(self, state: dict) -> None: ...


def disable_at(env_cfg: Mapping[str, Any]) -> tuple[int | None, int | None]:
    """(frames, episodes) of ``env.disable_at``; (None, None) = legs disabled from the start."""
    at = env_cfg.get("disable_at") or {}
    return at.get("frames"), at.get("episodes")


def switch_due(at: tuple[int | None, int | None], frames: int, episodes: int) -> bool:
    """Whether a switch at ``at`` = (frames, episodes) (see ``disable_at``) has come."""
    at_frames, at_episodes = at
    return (at_frames is not None and frames >= at_frames) or (
        at_episodes is not None and episodes >= at_episodes
    )


def start_config(env_cfg: Mapping[str, Any]) -> dict:
    """The env config to build with: every leg working while a switch is still to come."""
    cfg = dict(plain(env_cfg))
    if any(v is not None for v in disable_at(cfg)) and "disabled_legs" in (cfg.get("kwargs") or {}):
        cfg["kwargs"] = {**(cfg.get("kwargs") or {}), "disabled_legs": []}
    return cfg


class LegSchedule:
    """Disables ``legs`` in every env of ``envs`` (training and evaluation) at once, when
    ``frames`` or ``episodes`` of training have been collected.

    The loop asks after each collector batch, so the switch lands on the first batch
    boundary at or past the count. With neither count set the legs were disabled from the
    start (the env's own kwargs) and nothing is left to do.
    """

    def __init__(
        self,
        envs: Sequence,
        legs: Sequence[int],
        frames: int | None = None,
        episodes: int | None = None,
    ):
        self.envs = list(envs)
        self.frames, self.episodes = frames, episodes
        self.switched = frames is None and episodes is None
        self.legs = validate_legs(legs)
        if not self.switched:
            self._check_envs()  # fail now, not hours into the run when the switch comes

    def _check_envs(self) -> None:
        for env in self.envs:
            in_process = not isinstance(env, BatchedEnvBase)  # the eval env always is
            if in_process and not hasattr(env.unwrapped, "set_disabled_legs"):
                raise ConfigError(
                    f"env.disable_at={{frames: {self.frames}, episodes: {self.episodes}}} is "
                    f"invalid: {env.unwrapped} has no legs to disable (use env=ant_3leg)"
                )

    def due(self, frames: int, episodes: int) -> bool:
        return not self.switched and switch_due((self.frames, self.episodes), frames, episodes)

    def apply(self) -> None:
        for env in self.envs:
            call_unwrapped(env, "set_disabled_legs", self.legs)
        self.switched = True
        log.info("legs %s disabled in the training and evaluation envs", list(self.legs))

    def columns(self) -> dict[str, Any]:
        return {"working_legs": len(LEGS) - (len(self.legs) if self.switched else 0)}

    def state_dict(self) -> dict:
        return {"switched": self.switched}

    def load_state_dict(self, state: dict) -> None:
        """A resumed run past the switch rebuilds its envs with every leg: disable again."""
        if state["switched"] and not self.switched:
            self.apply()


def make_switches(env_cfg: Mapping[str, Any], envs: Sequence) -> list[EnvSwitch]:
    """The switches an env config asks for: a ``LegSchedule`` where it has ``disable_at``."""
    if "disable_at" not in env_cfg:
        return []
    legs = (env_cfg.get("kwargs") or {}).get("disabled_legs") or ()
    frames, episodes = disable_at(env_cfg)
    return [LegSchedule(envs, list(legs), frames, episodes)]
