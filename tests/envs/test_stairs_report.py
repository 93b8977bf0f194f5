"""sacrl/AntStairsReport-v0 against report 004's code (github.com/deveshj48/Learning-to-Walk-
Stairs at c52e8a3): C = Code/sac/environment/custom_ant.py, X = Code/sac/custom_ant/
ant_stairs.xml, R = Code/sac/environment/__init__.py. The numbers here are the code's, written
out, not read from the module under test."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from torchrl.envs.utils import check_env_specs

from sacrl.envs import make_env
from sacrl.envs.stairs_report import ENV_ID, AntStairsReportEnv
from tests.conftest import make_cfg

ZERO = np.zeros(8)


def place(env: AntStairsReportEnv, x: float, y: float, z: float) -> None:
    """Torso at (x, y, z), the joints as at the start, nothing moving."""
    qpos = env.init_qpos.copy()
    qpos[:3] = (x, y, z)
    env.set_state(qpos, np.zeros(env.model.nv))


@pytest.fixture
def env() -> AntStairsReportEnv:
    env = AntStairsReportEnv()
    env.reset(seed=0)
    return env


def test_observation_is_27_values_qpos_without_xy_then_qvel(env):
    # C:240 obs_shape = 27; C:402-413 qpos[2:] then qvel (no contact forces, no target)
    assert env.observation_space.shape == (27,)
    obs, *_ = env.step(np.full(8, 0.3))
    assert obs.shape == (27,)
    np.testing.assert_array_equal(obs, np.concatenate([env.data.qpos[2:], env.data.qvel]))


def test_the_ten_boxes_and_the_target_are_the_codes():
    env = AntStairsReportEnv()
    mujoco.mj_forward(env.model, env.data)
    names = {env.model.geom(g).name for g in range(env.model.ngeom)}
    assert "floor" not in names  # X:23,25 (and scene.xml:28) comment every floor out
    # X:30 a body at (0, 10, 0); X:31-40 stair<k> at local (0, 0, 0.1 + 0.2 k), size 3 11-k 0.1
    for k in range(10):
        geom = env.model.geom(f"stair{k}")
        np.testing.assert_allclose(env.data.geom(f"stair{k}").xpos, [0, 10, 0.1 + 0.2 * k])
        np.testing.assert_allclose(geom.size, [3, 11 - k, 0.1])
        assert (geom.conaffinity, geom.condim) == (1, 3)  # X:31-40
        np.testing.assert_allclose(geom.friction, [1, 0.5, 0.5])  # X:9, the default class
        np.testing.assert_allclose(geom.margin, 0.01)  # X:9
    assert "stair10" not in names
    np.testing.assert_allclose(env.data.body("target").xpos, [0, 10, 3])  # X:44
    np.testing.assert_allclose(env.model.geom("target").size, [0.5, 0.5, 0.5])  # X:45
    assert env.model.opt.timestep == 0.01 and env.frame_skip == 5  # X:3, C:251
    assert env.model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL  # X sets no cone


def test_start_is_the_codes_and_the_time_limit_10000():
    env = AntStairsReportEnv(reset_noise_scale=0.0)
    env.reset(seed=0)
    # X:53 torso at (0, 0, 0.75), Ant's orientation (facing +x); gym's init_qpos is qpos0
    np.testing.assert_array_equal(env.data.qpos[:7], [0, 0, 0.75, 1, 0, 0, 0])
    noisy = AntStairsReportEnv()  # C:201 reset_noise_scale 0.1, uniform on qpos (C:419-421)
    noisy.reset(seed=1)
    assert np.abs(noisy.data.qpos - env.init_qpos).max() <= 0.1
    assert gym.spec(ENV_ID).max_episode_steps == 10_000  # R:14


def test_forward_term_is_the_torsos_x_velocity_times_the_weight():
    # C:345-353: forward_reward = (x after - x before) / dt of the torso; weight 1 in the code
    for weight, vx in ((1.0, 1.5), (2.5, -0.7)):
        env = AntStairsReportEnv(forward_reward_weight=weight)
        env.reset(seed=2)
        qvel = np.zeros(env.model.nv)
        qvel[0] = vx  # in the air above the top box: moving along x, nothing in the way
        env.set_state(np.r_[0.0, 10.0, 4.0, env.init_qpos[3:]], qvel)
        before = env.data.body("torso").xpos[0]
        *_, info = env.step(np.full(8, 0.3))
        dx = env.data.body("torso").xpos[0] - before
        assert env.dt == pytest.approx(0.05)  # C:251 frame_skip 5 x X:3 timestep 0.01
        assert dx == pytest.approx(vx * env.dt, rel=1e-2)
        assert info["reward_forward"] == pytest.approx(weight * dx / env.dt, rel=1e-12)


def test_reward_is_the_codes_sum(env):
    # C:364-395: -1 if the distance grew, + forward + healthy (1, C:195), - 0.5 |a|^2 (C:192)
    action = np.linspace(-1, 1, 8)
    _, reward, _, _, info = env.step(action)
    assert info["reward_ctrl"] == pytest.approx(-0.5 * np.square(action).sum())
    assert info["reward_survive"] == 1.0 and info["reward_away"] in (0.0, -1.0)
    terms = ("reward_away", "reward_forward", "reward_survive", "reward_ctrl")
    assert reward == pytest.approx(sum(info[k] for k in terms))


def test_distance_penalty_when_the_horizontal_distance_to_the_cube_grew(env):
    # C:356-366: distance from the torso's (x, y) to the target's (x, y) (0, 10)
    healthy, action = np.ones(1, dtype=bool), np.zeros((1, 8))
    near, far = np.array([[0.0, 5.0]]), np.array([[0.0, 4.9]])
    _, away = env.reward_terms(near, far, action, healthy)
    _, toward = env.reward_terms(far, near, action, healthy)
    assert away["reward_away"] == -1.0 and toward["reward_away"] == 0.0
    side = np.array([[0.3, 5.0]])  # moving +x also takes it away from the cube
    assert env.reward_terms(near, side, action, healthy)[1]["reward_away"] == -1.0


@pytest.mark.parametrize(
    "x, y, z, ends",
    [
        (0.0, 10.0, 4.9, False),  # 2.9 m above the top box: healthy (C:283 max 3 + 2)
        (0.0, 10.0, 5.05, True),  # above target z + 2
        (0.0, 10.0, 3.8, False),  # above the cube: healthy
        (5.0, 0.0, 0.3, False),  # off the side, falling, but still above 0.2 (C:198)
        (5.0, 0.0, 0.15, True),  # below 0.2
    ],
)
def test_health_is_the_absolute_torso_height_in_0_2_to_target_z_plus_2(env, x, y, z, ends):
    # C:279-286: min_z 0.2 <= qpos z <= target xpos z + 2; C:290 terminated = not healthy
    assert env.data.body("target").xpos[2] + 2 == 5.0
    place(env, x, y, z)
    _, _, terminated, _, info = env.step(ZERO)
    assert terminated == ends == (not env.is_healthy)
    assert info["reward_survive"] == 1.0  # C:257: is_healthy or terminate_when_unhealthy


def test_info_stair_step_positions_and_distance(env):
    *_, info = env.step(ZERO)  # the start: over stair0 or stair1, 10 m from the cube
    assert info["stair_step"] in (0, 1)
    assert info["distance_to_target"] == pytest.approx(10.0, abs=0.3)
    place(env, 0.0, 2.5, 0.8 + 0.55)  # over stair3 (y in [2, 18]) only, not stair4 ([3, 17])
    *_, info = env.step(ZERO)
    assert info["stair_step"] == 3 and info["z_position"] == pytest.approx(1.35, abs=0.05)
    place(env, 0.0, 0.0, 0.75)  # back down: stair_step is the highest so far
    *_, info = env.step(ZERO)
    assert info["stair_step"] == 3
    place(env, 1.0, 10.0, 2.6)  # on the top box
    *_, info = env.step(ZERO)
    assert info["stair_step"] == 9 and info["x_position"] == pytest.approx(1.0, abs=0.15)
    _, info = env.reset(seed=1)
    assert info["stair_step"] in (0, 1)


def report_step(env: AntStairsReportEnv, action: np.ndarray):
    """C:344-399 (is_healthy C:279-286, healthy_reward C:254-259), one env, as written."""
    data = env.data
    before = data.body("torso").xpos[:2].copy()
    data.ctrl[:] = action
    mujoco.mj_step(env.model, data, nstep=5)
    mujoco.mj_rnePostConstraint(env.model, data)
    after = data.body("torso").xpos[:2].copy()
    x_velocity = (after - before)[0] / env.dt
    state = np.concatenate([data.qpos, data.qvel])
    healthy = np.isfinite(state).all() and 0.2 <= state[2] <= data.body("target").xpos[2] + 2
    target = data.body("target").xpos[:2].copy()
    rewards = 0
    if np.linalg.norm(after - target) > np.linalg.norm(before - target):
        rewards -= 1
    rewards += x_velocity + float(healthy or True) * 1.0
    reward = rewards - 0.5 * np.sum(np.square(action))
    return np.concatenate([data.qpos[2:], data.qvel]), reward, not healthy


def test_steps_as_the_reports_step_written_out():
    ours, theirs = AntStairsReportEnv(), AntStairsReportEnv()
    ours.reset(seed=5)
    theirs.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(60):
        action = rng.uniform(-0.4, 0.4, 8)
        obs, reward, terminated, *_ = ours.step(action)
        obs_ref, reward_ref, terminated_ref = report_step(theirs, action)
        np.testing.assert_array_equal(obs, obs_ref)
        assert reward == pytest.approx(reward_ref, rel=1e-12, abs=1e-12)
        assert terminated == terminated_ref
        if terminated:
            break


def test_snapshot_keeps_stair_step(env):
    place(env, 0.0, 2.5, 1.35)  # over stair3
    env.step(ZERO)
    state = env.get_snapshot()
    expected, *_, info = env.step(np.ones(8))
    fresh = AntStairsReportEnv()
    fresh.reset(seed=4)
    fresh.set_snapshot(state)
    obs, *_, fresh_info = fresh.step(np.ones(8))
    np.testing.assert_array_equal(obs, expected)
    assert fresh_info["stair_step"] == info["stair_step"] == 3


def test_config_and_torchrl_specs():
    cfg = make_cfg("env=stairs_report")
    assert cfg.env.id == ENV_ID
    check_env_specs(make_env(cfg.env, seed=0))


def test_preset_is_stairs_sac_vs_algorithm_on_the_reports_env():
    cfg = make_cfg("+experiment=stairs_report_sac_v", tiny=False)
    ref = make_cfg("+experiment=stairs_sac_v", tiny=False)
    assert cfg.env.name == "stairs_report" and cfg.algo == ref.algo
    a, o = cfg.algo, cfg.offpolicy
    assert (a.lr, a.hidden_sizes, a.tau, a.alpha, a.reward_scale) == (3e-4, [256, 256], 0.01, 1, 1)
    assert (o.batch_size, o.buffer_size, o.init_random_frames) == (128, 1_000_000, 1000)
    assert (cfg.total_frames, cfg.eval.every) == (300_000, 10_000)
