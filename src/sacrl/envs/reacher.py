"""Reacher (gymnasium Reacher-v5) with report 000's optional terminal state.

With ``tolerance`` set, an episode *terminates* (a true terminal state, so no bootstrap
past it) once the fingertip is within ``tolerance`` of the target. The reward is unchanged:
``-distance - |a|^2`` (the control penalty stays).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv

ENV_ID = "sacrl/Reacher-v0"


class ToleranceReacherEnv(ReacherEnv):
    """Reacher-v5 that ends the episode when the fingertip reaches the target."""

    def __init__(self, tolerance: float | None = None, **kwargs):
        if tolerance is not None and tolerance <= 0:
            raise ValueError(f"env.kwargs.tolerance must be > 0 or null, got {tolerance}")
        super().__init__(**kwargs)
        self.tolerance = tolerance

    def fingertip_distance(self) -> float:
        delta = self.get_body_com("fingertip") - self.get_body_com("target")
        return float(np.linalg.norm(delta))

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        distance = self.fingertip_distance()
        info["distance"] = distance
        if self.tolerance is not None and distance < self.tolerance:
            terminated = True
        return obs, reward, terminated, truncated, info


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=ToleranceReacherEnv, max_episode_steps=50)
