"""sacrl/AntLegs-v0: a disabled leg gets no torque, everything else stays Ant-v5."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from torchrl.envs.utils import check_env_specs

from sacrl.envs import make_env
from sacrl.envs.ant import ENV_ID, AntLegsEnv, leg_actuators

LEG_JOINTS = {leg: (f"hip_{leg}", f"ankle_{leg}") for leg in (1, 2, 3, 4)}


def leg_dofs(env: AntLegsEnv, leg: int) -> list[int]:
    return [int(env.model.jnt_dofadr[env.model.joint(j).id]) for j in LEG_JOINTS[leg]]


def test_leg_numbering_read_from_model():
    env = AntLegsEnv()
    assert leg_actuators(env.model) == {4: [0, 1], 1: [2, 3], 2: [4, 5], 3: [6, 7]}
    for leg, actuators in leg_actuators(env.model).items():
        joints = [env.model.joint(int(env.model.actuator_trnid[a, 0])).name for a in actuators]
        assert tuple(joints) == LEG_JOINTS[leg]


@pytest.mark.parametrize("leg", [1, 2, 3, 4])
def test_disabled_leg_gets_no_torque_others_unchanged(leg):
    three, four = AntLegsEnv(disabled_legs=[leg]), AntLegsEnv()
    three.reset(seed=3)
    four.reset(seed=3)
    rng = np.random.default_rng(leg)
    dead = leg_dofs(three, leg)
    alive = [d for other in (1, 2, 3, 4) if other != leg for d in leg_dofs(three, other)]
    for _ in range(5):
        action = rng.uniform(-5.0, 5.0, size=8)  # beyond ctrlrange too: MuJoCo clamps it
        four.set_state(three.data.qpos.copy(), three.data.qvel.copy())
        three.step(action)
        four.step(action)
        np.testing.assert_array_equal(three.data.qfrc_actuator[dead], 0.0)
        assert np.abs(four.data.qfrc_actuator[dead]).min() > 0.0
        np.testing.assert_allclose(three.data.qfrc_actuator[alive], four.data.qfrc_actuator[alive])


@pytest.mark.parametrize("cfrc", [True, False])
def test_observation_shape_unchanged(cfrc):
    stock = gym.make("Ant-v5", include_cfrc_ext_in_observation=cfrc)
    env = AntLegsEnv(disabled_legs=[2], include_cfrc_ext_in_observation=cfrc)
    obs, _ = env.reset(seed=0)
    assert obs.shape == stock.observation_space.shape == env.observation_space.shape
    obs, *_ = env.step(env.action_space.sample())
    assert obs.shape == stock.observation_space.shape


def test_set_disabled_legs_at_run_time_and_back():
    env = AntLegsEnv()
    env.reset(seed=0)
    gear, rgba = env.model.actuator_gear.copy(), env.model.geom_rgba.copy()
    assert env.working_legs == 4
    env.set_disabled_legs([3, 2])
    assert env.disabled_legs == (2, 3) and env.working_legs == 2
    assert np.all(env.model.actuator_gear[4:8, 0] == 0.0)
    np.testing.assert_array_equal(env.model.actuator_gear[:4], gear[:4])
    assert not np.allclose(env.model.geom_rgba, rgba)
    *_, info = env.step(np.ones(8))
    assert info["working_legs"] == 2
    env.set_disabled_legs([])
    np.testing.assert_array_equal(env.model.actuator_gear, gear)
    np.testing.assert_array_equal(env.model.geom_rgba, rgba)
    assert env.working_legs == 4


@pytest.mark.parametrize("bad", [[0], [5], [1, 7], [1.5], ["1"], [True], 1, "12"])
def test_bad_leg_numbers_raise_naming_the_key(bad):
    with pytest.raises(ValueError, match="disabled_legs"):
        AntLegsEnv(disabled_legs=bad)
    env = AntLegsEnv()
    with pytest.raises(ValueError, match="disabled_legs"):
        env.set_disabled_legs(bad)


def test_gymnasium_make_and_pickle():
    env = gym.make(ENV_ID, disabled_legs=[1])
    assert env.spec.max_episode_steps == 1000
    _, info = env.reset(seed=0)
    assert info["working_legs"] == 3
    *_, info = env.step(env.action_space.sample())
    assert info["working_legs"] == 3
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    assert clone.disabled_legs == (1,)
    assert np.all(clone.model.actuator_gear[2:4, 0] == 0.0)


def test_snapshot_keeps_disabled_legs():
    env = AntLegsEnv(disabled_legs=[2])
    env.reset(seed=0)
    env.step(np.ones(8))
    state = env.get_snapshot()
    expected, *_ = env.step(np.ones(8))
    fresh = AntLegsEnv()
    fresh.reset(seed=5)
    fresh.set_snapshot(state)
    assert fresh.disabled_legs == (2,)
    obs, *_ = fresh.step(np.ones(8))
    np.testing.assert_array_equal(obs, expected)


def test_torchrl_specs():
    env = make_env({"id": ENV_ID, "kwargs": {"disabled_legs": [4]}}, seed=0)
    check_env_specs(env)
    assert env.observation_spec["observation"].shape[-1] == 105


@pytest.mark.parametrize("kwargs", [{}, {"include_cfrc_ext_in_observation": False}])
def test_step_is_gymnasium_ant_v5_bit_for_bit(kwargs):
    """Our leaner step gives exactly Ant-v5's observation, reward, termination and info,
    through falls (strong random actions make the ant unhealthy: terminated=True)."""
    from gymnasium.envs.mujoco.ant_v5 import AntEnv

    ours, ref = AntLegsEnv(**kwargs), AntEnv(**kwargs)
    rng = np.random.default_rng(0)
    terminations = 0
    for episode in range(3):
        a, _ = ours.reset(seed=episode)
        b, _ = ref.reset(seed=episode)
        np.testing.assert_array_equal(a, b)
        for t in range(300):
            action = rng.uniform(-1, 1, 8).astype(np.float32 if t % 2 else np.float64)
            mine, theirs = ours.step(action), ref.step(action)
            np.testing.assert_array_equal(mine[0], theirs[0])
            assert mine[0].dtype == theirs[0].dtype
            assert mine[1] == theirs[1] and mine[2] == theirs[2] and mine[3] == theirs[3]
            assert {k: v for k, v in mine[4].items() if k != "working_legs"} == theirs[4]
            assert mine[4]["working_legs"] == 4
            if theirs[2]:
                terminations += 1
                break
    assert terminations  # the unhealthy branch was compared too


def test_step_rejects_a_wrong_action_shape():
    env = AntLegsEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action shape"):
        env.step(np.zeros(3))
