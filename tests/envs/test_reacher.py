"""Reacher with report 000's terminal state: inside the tolerance the episode terminates."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sacrl.envs  # noqa: F401  (registers sacrl/Reacher-v0)


def put_fingertip_on_target(env) -> None:
    """Move the target onto the fingertip (the target's qpos is the last two joints)."""
    inner = env.unwrapped
    qpos, qvel = inner.data.qpos.copy(), inner.data.qvel.copy()
    qpos[-2:] = 0.0
    inner.set_state(qpos, qvel)
    tip = inner.get_body_com("fingertip")[:2]
    qpos[-2:] = tip
    qvel[:] = 0.0
    inner.set_state(qpos, qvel)


def test_inside_tolerance_terminates():
    env = gym.make("sacrl/Reacher-v0", tolerance=0.01)
    env.reset(seed=0)
    put_fingertip_on_target(env)
    _, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert info["distance"] < 0.01
    assert terminated and not truncated
    assert reward == pytest.approx(-info["distance"])  # control penalty zero at a = 0


def test_outside_tolerance_goes_on_and_control_penalty_stays():
    env = gym.make("sacrl/Reacher-v0", tolerance=1e-4)
    env.reset(seed=0)
    action = np.array([0.5, -0.5])
    _, reward, terminated, _, info = env.step(action)
    assert not terminated and info["distance"] > 1e-4
    assert reward == pytest.approx(-info["distance"] - np.square(action).sum(), abs=1e-6)


def test_without_tolerance_never_terminates():
    env = gym.make("sacrl/Reacher-v0")
    env.reset(seed=0)
    put_fingertip_on_target(env)
    assert not env.step(np.zeros(2))[2]


def test_bad_tolerance_names_the_key():
    with pytest.raises(ValueError, match="tolerance"):
        gym.make("sacrl/Reacher-v0", tolerance=-1.0)
