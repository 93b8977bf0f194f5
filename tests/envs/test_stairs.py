"""sacrl/AntStairs-v0: geometry, health relative to the step below, reward signs, info."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from torchrl.envs.utils import check_env_specs

from sacrl.envs import make_env
from sacrl.envs.stairs import ENV_ID, AntStairsEnv

STAND = 0.55  # torso height of an Ant standing on flat ground


def geom_names(env: AntStairsEnv) -> set[str]:
    return {env.model.geom(g).name for g in range(env.model.ngeom)}


def place(env: AntStairsEnv, x: float, y: float, z: float) -> None:
    """Put the torso at (x, y, z), the joints as at the start, nothing moving."""
    qpos = env.init_qpos.copy()
    qpos[:3] = (x, y, z)
    env.set_state(qpos, np.zeros(env.model.nv))


@pytest.mark.parametrize(
    "n_steps, rise, tread, width, start, top",
    [(10, 0.2, 1.0, 6.0, 1.0, 4.0), (3, 0.35, 0.6, 4.0, 2.0, 2.5)],
)
def test_step_geoms_where_configured(n_steps, rise, tread, width, start, top):
    env = AntStairsEnv(
        n_steps=n_steps,
        rise=rise,
        tread=tread,
        stair_width=width,
        start_distance=start,
        top_length=top,
    )
    names = geom_names(env)
    assert {f"stair_{k}" for k in range(1, n_steps + 1)} <= names
    assert f"stair_{n_steps + 1}" not in names
    for k in range(1, n_steps + 1):
        geom = env.model.geom(f"stair_{k}")
        (cx, cy, cz), (hx, hy, hz) = geom.pos, geom.size
        depth = top if k == n_steps else tread
        np.testing.assert_allclose([cx - hx, cx + hx], [-width / 2, width / 2])
        front = start + (k - 1) * tread
        np.testing.assert_allclose([cy - hy, cy + hy], [front, front + depth])
        np.testing.assert_allclose([cz - hz, cz + hz], [0.0, k * rise], atol=1e-12)
    target = env.model.geom("target")
    np.testing.assert_allclose(target.pos[2] - target.size[2], n_steps * rise)  # rests on top
    np.testing.assert_allclose(target.pos[1], start + (n_steps - 1) * tread + top / 2)
    np.testing.assert_allclose(target.size, 0.5)


def test_floor_removed_by_default_kept_on_request():
    names = geom_names(AntStairsEnv())
    assert "floor" not in names and "landing" in names
    names = geom_names(AntStairsEnv(keep_floor=True))
    assert "floor" in names and "landing" not in names


@pytest.mark.parametrize("keep_floor", [False, True])
def test_ant_starts_on_ground_facing_the_stairs(keep_floor):
    env = AntStairsEnv(keep_floor=keep_floor, reset_noise_scale=0.0)
    env.reset(seed=0)
    for _ in range(40):
        *_, terminated, _, info = env.step(np.zeros(8))
        assert not terminated
    assert 0.4 < env.data.qpos[2] < 0.7 and info["stair_step"] == 0
    heading = env.data.body("torso").xmat.reshape(3, 3)[:, 0]  # the body's +x in the world
    np.testing.assert_allclose(heading, [0.0, 1.0, 0.0], atol=1e-2)


def test_health_relative_to_the_surface_below():
    env = AntStairsEnv()
    env.reset(seed=0)
    top_y = env.model.geom("stair_10").pos[1] - 1.0
    place(env, 0.0, top_y, 2.0 + STAND)
    assert env.is_healthy  # standing on the top step
    place(env, 0.0, 4.5, 0.8 + STAND)
    assert env.is_healthy  # on step 4 (top at 0.8 m)
    place(env, 0.0, 4.5, 0.8 + 0.1)
    assert not env.is_healthy  # 0.9 m is healthy for Ant's absolute check, not 0.1 m above step 4
    place(env, 0.0, 0.0, 2.0 + STAND)
    assert not env.is_healthy  # flying high above the landing
    place(env, 5.0, top_y, 2.0 + STAND)
    assert not env.is_healthy  # off the side of the stairs: nothing under it
    place(env, 0.0, 0.0, -0.5)
    assert not env.is_healthy  # fallen below the landing, no floor to stop it


def test_progress_and_penalty_signs():
    env = AntStairsEnv(distance_penalty=2.5)
    env.reset(seed=0)
    zero = np.zeros(8)
    place(env, 0.0, 0.0, STAND)
    far = env.distance_to_target()
    place(env, 0.0, 0.1, STAND)
    near = env.distance_to_target()
    assert near < far
    _, toward = env.reward_terms(far, near, zero)
    assert toward["reward_forward"] == pytest.approx((far - near) / env.dt)
    assert toward["reward_away"] == 0.0
    _, away = env.reward_terms(near, far, zero)
    assert away["reward_forward"] < 0.0 and away["reward_away"] == -2.5
    reward_toward, _ = env.reward_terms(far, near, zero)
    reward_away, _ = env.reward_terms(near, far, zero)
    assert reward_toward - reward_away == pytest.approx(2 * (far - near) / env.dt + 2.5)


def test_info_stair_step_and_target():
    env = AntStairsEnv()
    env.reset(seed=0)
    *_, info = env.step(np.zeros(8))
    assert info["stair_step"] == 0 and not info["reached_target"]
    assert info["distance_to_target"] == pytest.approx(12.0, abs=0.3)
    place(env, 0.0, 3.5, 0.6 + STAND)  # over step 3
    *_, info = env.step(np.zeros(8))
    assert info["stair_step"] == 3
    place(env, 0.0, 0.0, STAND)  # back down: stair_step is the highest so far
    *_, info = env.step(np.zeros(8))
    assert info["stair_step"] == 3
    place(env, 0.0, 10.9, 2.0 + STAND)  # on the top step, just in front of the cube
    _, _, terminated, _, info = env.step(np.zeros(8))
    assert info["stair_step"] == 10 and info["reached_target"] and not terminated
    _, info = env.reset(seed=1)
    assert info["stair_step"] == 0


def test_snapshot_keeps_stair_step():
    env = AntStairsEnv()
    env.reset(seed=0)
    place(env, 0.0, 3.5, 0.6 + STAND)
    env.step(np.zeros(8))
    state = env.get_snapshot()
    expected, _, _, _, info = env.step(np.ones(8))
    fresh = AntStairsEnv()
    fresh.reset(seed=4)
    fresh.set_snapshot(state)
    obs, _, _, _, fresh_info = fresh.step(np.ones(8))
    np.testing.assert_array_equal(obs, expected)
    assert fresh_info["stair_step"] == info["stair_step"] == 3


def test_terminate_at_target():
    env = AntStairsEnv(terminate_at_target=True)
    env.reset(seed=0)
    place(env, 0.0, 10.9, 2.0 + STAND)
    _, _, terminated, _, _ = env.step(np.zeros(8))
    assert terminated


def test_gymnasium_make_observation():
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == 1000
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape == (30,)
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    unwrapped = env.unwrapped
    np.testing.assert_allclose(obs[-3:], unwrapped.stairs.target_centre - unwrapped.data.qpos[:3])
    assert gym.make(ENV_ID, include_cfrc_ext_in_observation=True).observation_space.shape == (108,)


@pytest.mark.parametrize("key, value", [("n_steps", 0), ("rise", 0.0), ("tread", -1.0)])
def test_bad_dimensions_raise_naming_the_key(key, value):
    with pytest.raises(ValueError, match=key):
        AntStairsEnv(**{key: value})


def test_torchrl_specs():
    env = make_env({"id": ENV_ID, "kwargs": {"n_steps": 4}}, seed=0)
    check_env_specs(env)
    assert env.observation_spec["observation"].shape[-1] == 30


def spread(xs, ys) -> float:
    """RMS distance of the points from their mean: sqrt(var x + var y)."""
    return float(np.sqrt(np.var(xs) + np.var(ys)))


def test_torso_spread_is_the_spread_of_the_episodes_torso_positions():
    """info["torso_spread"], the exploration measure: over the reset position and every step's
    so far, so the episode's last step (reduction ``last``) holds the whole episode's."""
    env = AntStairsEnv()
    _, info = env.reset(seed=0)
    xs, ys = [info["x_position"]], [info["y_position"]]
    assert info["torso_spread"] == 0.0
    rng = np.random.default_rng(0)
    for k in range(60):
        if k == 30:
            place(env, 1.5, 2.0, STAND)  # a jump, so the spread is not only the jitter
        *_, info = env.step(rng.uniform(-1, 1, 8))
        xs.append(info["x_position"])
        ys.append(info["y_position"])
        assert info["torso_spread"] == pytest.approx(spread(xs, ys), rel=1e-9, abs=1e-12)
    assert info["torso_spread"] > 0.5
    _, info = env.reset(seed=1)
    assert info["torso_spread"] == 0.0  # a new episode starts over


def test_snapshot_keeps_the_torso_spread():
    env = AntStairsEnv()
    env.reset(seed=0)
    for action in np.random.default_rng(1).uniform(-1, 1, (20, 8)):
        env.step(action)
    state = env.get_snapshot()
    *_, info = env.step(np.ones(8))
    fresh = AntStairsEnv()
    fresh.reset(seed=4)
    fresh.set_snapshot(state)
    *_, fresh_info = fresh.step(np.ones(8))
    assert fresh_info["torso_spread"] == info["torso_spread"] > 0


def test_torso_spread_is_an_info_key_of_the_stairs_config():
    """conf/env/stairs.yaml lists it with reduction last: eval/torso_spread is the mean over
    evaluation episodes of each episode's spread."""
    from sacrl.evaluation import evaluate
    from tests.conftest import make_cfg

    cfg = make_cfg("env=stairs", "env.max_episode_steps=30")
    assert cfg.env.info_keys.torso_spread == "last"
    env = make_env(cfg.env, seed=0)
    policy = lambda td: td.set("action", env.action_spec.rand())  # noqa: E731
    stats = evaluate(env, policy, episodes=2, seed=0, info_keys=cfg.env.info_keys)
    assert stats["eval/torso_spread"] > 0
