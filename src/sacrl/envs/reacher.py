"""Reacher (gymnasium Reacher-v5) with report 000's optional terminal state.

With ``tolerance`` set, an episode *terminates* (a true terminal state, so no bootstrap
past it) once the fingertip is within ``tolerance`` of the target. The reward is unchanged:
``-distance - |a|^2`` (the control penalty stays).

``step`` is Reacher-v5's step written with the body indices looked up once and the
observation filled in place: the same simulation calls, the same observation, reward and
info (a test compares them with gymnasium's ``ReacherEnv.step`` bit for bit), at about a
third of the Python cost. ES rollouts, whose cost is almost all env steps, gain most.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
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
        self._fingertip = self.model.body("fingertip").id
        self._target = self.model.body("target").id

    def fingertip_distance(self) -> float:
        delta = self.get_body_com("fingertip") - self.get_body_com("target")
        return float(np.linalg.norm(delta))

    def step(self, action):
        if np.shape(action) != (self.model.nu,):
            raise ValueError(f"action shape {np.shape(action)}, expected ({self.model.nu},)")
        model, data = self.model, self.data
        data.ctrl[:] = action
        mujoco.mj_step(model, data, nstep=self.frame_skip)
        mujoco.mj_rnePostConstraint(model, data)  # as gymnasium's MujocoEnv does
        vec = data.xpos[self._fingertip] - data.xpos[self._target]
        qpos, qvel = data.qpos, data.qvel
        obs = np.empty(10)
        np.cos(qpos[:2], out=obs[0:2])
        np.sin(qpos[:2], out=obs[2:4])
        obs[4:6] = qpos[2:]
        obs[6:8] = qvel[:2]
        obs[8:10] = vec[:2]
        distance = np.sqrt(vec.dot(vec))  # what np.linalg.norm computes for a vector
        reward_dist = -distance * self._reward_dist_weight
        reward_ctrl = -np.square(action).sum() * self._reward_control_weight
        info = {"reward_dist": reward_dist, "reward_ctrl": reward_ctrl, "distance": float(distance)}
        if self.render_mode == "human":
            self.render()
        terminated = self.tolerance is not None and distance < self.tolerance
        return obs, reward_dist + reward_ctrl, bool(terminated), False, info


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=ToleranceReacherEnv, max_episode_steps=50)
