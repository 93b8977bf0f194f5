"""Envs whose step is written for a batch: ``step`` is ``step_many`` on one env.

An env class that mixes in ``StepsMany`` defines ``step_many(envs, actions)``: one step of
each env in ``envs``, returning observations, rewards, terminations and info terms as arrays
with one row per env (the physics per env, the rest once for the batch). ES's lockstep
rollouts call it on a batch of members (``loops/evolution/population.py``), the evaluation
on its episodes side by side (``sacrl.evaluation``); everything else calls ``step``, which is
the same function on a batch of one, so the env has one definition of its step.
"""

from __future__ import annotations

import numpy as np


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
