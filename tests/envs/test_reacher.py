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


@pytest.mark.parametrize("seed", [0, 3])
def test_step_is_gymnasium_reacher_v5_bit_for_bit(seed):
    """Our leaner step gives exactly Reacher-v5's observation, reward and info."""
    from gymnasium.envs.mujoco.reacher_v5 import ReacherEnv

    ours = gym.make("sacrl/Reacher-v0").unwrapped
    ref = ReacherEnv()
    o1, _ = ours.reset(seed=seed)
    o2, _ = ref.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(seed)
    for t in range(120):
        action = rng.uniform(-1, 1, 2).astype(np.float32 if t % 2 else np.float64)
        a, b = ours.step(action), ref.step(action)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[0].dtype == b[0].dtype
        assert a[1] == b[1] and a[2] is False and a[3] == b[3]
        assert a[4]["reward_dist"] == b[4]["reward_dist"]
        assert a[4]["reward_ctrl"] == b[4]["reward_ctrl"]
        assert a[4]["distance"] == -b[4]["reward_dist"]  # weight 1


def test_step_rejects_a_wrong_action_shape():
    env = gym.make("sacrl/Reacher-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action shape"):
        env.step(np.zeros(3))
