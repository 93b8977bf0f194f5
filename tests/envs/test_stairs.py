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
    place(env, 0.0, 0.0, STAND)
    far = env.distances(env.data.qpos[None])
    place(env, 0.0, 0.1, STAND)
    near = env.distances(env.data.qpos[None])
    assert near < far
    rest = (np.zeros((1, 8)), np.ones(1, dtype=bool), np.zeros((1, env.model.nbody, 6)))
    reward_toward, toward = env.reward_terms(far, near, *rest)
    assert toward["reward_forward"] == pytest.approx((far - near) / env.dt)
    assert toward["reward_away"] == 0.0
    reward_away, away = env.reward_terms(near, far, *rest)
    assert away["reward_forward"] < 0.0 and away["reward_away"] == -2.5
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


def reference_step(env, action):
    """The stairs step as it was written before ``step_many`` (one env, scalar arithmetic),
    kept here as the specification the batched step must reproduce bit for bit."""
    target, stairs, data = env._target, env.stairs, env.data

    def distance():
        return float(np.hypot(*(target[:2] - data.qpos[:2])))

    def step_index(x, y):
        end = stairs.step_front(stairs.n_steps) + stairs.top_length
        if abs(x) > stairs.width / 2 or not stairs.start_distance <= y < end:
            return 0
        return min(stairs.n_steps, int((y - stairs.start_distance) // stairs.tread) + 1)

    def healthy():
        x, y, z = data.qpos[:3]
        height = z - step_index(x, y) * stairs.rise
        min_z, max_z = env._healthy_z_range
        state = np.concatenate([data.qpos.flat, data.qvel.flat])
        return bool(np.isfinite(state).all() and min_z <= height <= max_z)

    before = distance()
    env.do_simulation(action, env.frame_skip)
    after = distance()
    progress = env._forward_reward_weight * (before - after) / env.dt
    penalty = -env._distance_penalty * float(after > before)
    survive = float(healthy() * env._healthy_reward)
    ctrl = float(env._ctrl_cost_weight * np.sum(np.square(action)))
    contact_forces = np.clip(data.cfrc_ext, *env._contact_force_range)
    contact = float(env._contact_cost_weight * np.sum(np.square(contact_forces)))
    reward = progress + penalty + survive - ctrl - contact
    x, y = data.qpos[:2]
    env._stair_step = max(env._stair_step, step_index(x, y))
    half = stairs.target_size / 2
    gap = np.maximum(np.abs(data.qpos[:3] - target) - half, 0.0)
    reached = bool(np.linalg.norm(gap) <= env._reach_threshold)
    info = {
        "reward_forward": progress,
        "reward_away": penalty,
        "reward_ctrl": -ctrl,
        "reward_contact": -contact,
        "reward_survive": survive,
        "x_position": float(x),
        "y_position": float(y),
        "stair_step": env._stair_step,
        "reached_target": reached,
        "distance_to_target": distance(),
        "torso_spread": env._spread.add(np.array([x, y])),
    }
    terminated = env._terminate_when_unhealthy and not healthy()
    terminated = terminated or (env._terminate_at_target and reached)
    position = (
        data.qpos.flatten()[2:]
        if env._exclude_current_positions_from_observation
        else data.qpos.flatten()
    )
    parts = [position, data.qvel.flatten()]
    if env._include_cfrc_ext_in_observation:
        parts.append(contact_forces[1:].flatten())
    obs = np.concatenate((np.concatenate(parts), target - data.qpos[:3]))
    return obs, reward, bool(terminated), False, info


VARIANTS = [
    {},
    {"include_cfrc_ext_in_observation": True, "contact_cost_weight": 5e-4},
    {"terminate_at_target": True, "distance_penalty": 2.5},
]


def episode_starts(env: AntStairsEnv, k: int) -> None:
    """Start k of a few: on the landing, over step 3, on the top step before the cube, high
    above the landing (it falls: unhealthy)."""
    spots = [None, (0.0, 3.5, 0.6 + STAND), (0.0, 10.9, 2.0 + STAND), (0.0, 0.0, 2.0 + STAND)]
    if spots[k % 4] is not None:
        place(env, *spots[k % 4])


@pytest.mark.parametrize("kwargs", VARIANTS)
def test_step_is_the_scalar_stairs_step_bit_for_bit(kwargs):
    """``step`` (``step_many`` on one env) against the scalar definition it replaced: the
    same observations, rewards, terminations and infos, value for value, on episodes that
    walk the landing, stand on a step, reach the cube and fall."""
    new, old = AntStairsEnv(**kwargs), AntStairsEnv(**kwargs)
    rng = np.random.default_rng(3)
    ended = 0
    for k in range(8):
        for env in (new, old):
            env.reset(seed=k)
            episode_starts(env, k)
        for _ in range(60):
            action = rng.uniform(-1, 1, 8).astype(rng.choice([np.float32, np.float64]))
            got, want = new.step(action), reference_step(old, action)
            np.testing.assert_array_equal(got[0], want[0])
            assert got[1:4] == want[1:4]
            assert got[4] == want[4] and list(got[4]) == list(want[4])
            if got[2]:
                ended += 1
                break
    assert ended >= 2  # falls (and, with terminate_at_target, the cube) were among them


def test_step_many_is_each_envs_step():
    """ES's lockstep call on 5 envs at once gives each env what its own ``step`` gives."""
    batch = [AntStairsEnv() for _ in range(5)]
    lone = [AntStairsEnv() for _ in range(5)]
    for k, (a, b) in enumerate(zip(batch, lone, strict=True)):
        a.reset(seed=k)
        b.reset(seed=k)
        episode_starts(a, k)
        episode_starts(b, k)
    rng = np.random.default_rng(0)
    for _ in range(40):
        actions = rng.uniform(-1, 1, (5, 8))
        obs, reward, terminated, info = AntStairsEnv.step_many(batch, actions)
        for i, env in enumerate(lone):
            want = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], want[0])
            assert (reward[i], bool(terminated[i])) == (want[1], want[2])
            assert {k: v[i].item() for k, v in info.items()} == want[4]
