"""Reacher (gymnasium Reacher-v5) with an optional terminal state: the fingertip within a
tolerance of the target.

With ``tolerance`` set, an episode *terminates* (a true terminal state, so no bootstrap
past it) once the fingertip is within ``tolerance`` of the target. The reward is unchanged:
``-distance - |a|^2`` (the control penalty stays).

``step_many`` is Reacher-v5's step for several envs at once, with the body indices looked up
once and the observation and reward computed as arrays: the same simulation calls, the same
observation, reward and info (a test compares them with gymnasium's ``ReacherEnv.step`` bit
for bit). ``step`` is ``step_many`` on one env; ES's lockstep rollouts call it on a whole
batch of members, whose cost is almost all env steps.
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv

from sacrl.envs.batched import StepsMany

ENV_ID = "sacrl/Reacher-v0"


class ToleranceReacherEnv(StepsMany, ReacherEnv):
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

    @staticmethod
    def step_many(envs: list[ToleranceReacherEnv], actions: np.ndarray):
        """One Reacher-v5 step of each env in ``envs`` (action ``actions[i]``): observations
        [n, 10], rewards [n], terminated [n] and the info terms as arrays [n].

        The one definition of Reacher's step: ``step`` calls it for one env, ES's lockstep
        rollouts for many (``population.py`` uses an env's ``step_many`` where it has one).
        The physics is one ``mj_step`` per env; the observation and reward are computed once
        for all of them, since ES on Reacher is almost all per-step Python. The envs share
        their settings (reward weights, tolerance): those of ``envs[0]`` apply."""
        n, first = len(envs), envs[0]
        qpos = np.empty((n, first.model.nq))
        qvel = np.empty((n, first.model.nv))
        xpos = np.empty((n, first.model.nbody, 3))
        for i, env in enumerate(envs):  # the per-member Python is kept to the physics calls
            model, data = env.model, env.data
            data.ctrl[:] = actions[i]
            mujoco.mj_step(model, data, nstep=env.frame_skip)
            mujoco.mj_rnePostConstraint(model, data)  # as gymnasium's MujocoEnv does
            qpos[i], qvel[i], xpos[i] = data.qpos, data.qvel, data.xpos
        vec = xpos[:, first._fingertip] - xpos[:, first._target]
        distance = np.sqrt(np.vecdot(vec, vec))  # bit for bit np.linalg.norm of each row
        obs = np.empty((n, 10))
        np.cos(qpos[:, :2], out=obs[:, 0:2])
        np.sin(qpos[:, :2], out=obs[:, 2:4])
        obs[:, 4:6] = qpos[:, 2:]
        obs[:, 6:8] = qvel[:, :2]
        obs[:, 8:10] = vec[:, :2]
        reward_dist = -distance * first._reward_dist_weight
        reward_ctrl = -np.square(actions).sum(-1) * first._reward_control_weight
        tolerance = first.tolerance
        terminated = distance < tolerance if tolerance is not None else np.zeros(n, dtype=bool)
        info = {"reward_dist": reward_dist, "reward_ctrl": reward_ctrl, "distance": distance}
        return obs, reward_dist + reward_ctrl, terminated, info


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=ToleranceReacherEnv, max_episode_steps=50)
