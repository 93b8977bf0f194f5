"""DrakeReachEnv (issue 5): IK reset, reward against independent kinematics, one-step tracking,
joint limits, rebuild after an integration failure, TorchRL specs, offscreen rendering and MP4
videos."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("pydrake")

from pydrake.multibody.parsing import Parser  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from sacrl.envs import make_env  # noqa: E402
from sacrl.envs.drake_reach import (  # noqa: E402
    ENV_ID,
    IK_TOLERANCE,
    LIMIT_MARGIN,
    PLAN_DURATION,
    URDF_PATH,
    DrakeReachEnv,
)


@pytest.fixture(scope="module")
def env() -> DrakeReachEnv:
    return DrakeReachEnv()


class Kinematics:
    """Our own plant from the URDF, so the test does not trust the env's kinematics."""

    def __init__(self) -> None:
        self.plant = MultibodyPlant(0.0)
        Parser(self.plant).AddModels(str(URDF_PATH))
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.ee = self.plant.GetFrameByName("iiwa_link_ee")
        self.low = self.plant.GetPositionLowerLimits()
        self.high = self.plant.GetPositionUpperLimits()
        self.max_speed = self.plant.GetVelocityUpperLimits()

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        self.plant.SetPositions(self.context, q)
        pose = self.plant.CalcRelativeTransform(self.context, self.plant.world_frame(), self.ee)
        return np.array(pose.translation())


@pytest.fixture(scope="module")
def fk() -> Kinematics:
    return Kinematics()


def test_registered_with_75_steps() -> None:
    assert gym.spec(ENV_ID).max_episode_steps == 75


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_reset_puts_end_effector_at_the_sampled_start(env, fk, seed) -> None:
    obs, info = env.reset(seed=seed)
    ee = fk.ee_position(obs[:7])
    assert np.max(np.abs(ee - env.start_position)) <= IK_TOLERANCE + 1e-6
    np.testing.assert_allclose(obs[7:14], 0.0)  # at rest
    np.testing.assert_allclose(obs[14:17], ee, atol=1e-9)
    np.testing.assert_allclose(obs[17:20], env.goal - ee, atol=1e-9)
    assert np.all(env.goal >= env.workspace_low) and np.all(env.goal <= env.workspace_high)
    assert info["distance"] > env.success_tolerance and not info["is_success"]


def test_same_seed_same_episode(env) -> None:
    first = env.reset(seed=7)[0]
    np.testing.assert_array_equal(env.reset(seed=7)[0], first)


def test_reward_is_minus_the_distance_from_forward_kinematics(env, fk) -> None:
    env.reset(seed=4)
    rng = np.random.default_rng(4)
    for _ in range(5):
        obs, reward, terminated, _, info = env.step(rng.uniform(-1, 1, 7))
        distance = np.linalg.norm(env.goal - fk.ee_position(obs[:7]))
        assert reward == pytest.approx(-distance, abs=1e-9)
        assert info["distance"] == pytest.approx(distance, abs=1e-9)
        assert terminated == info["is_success"] == (distance < env.success_tolerance)


def test_squared_distance_option(fk) -> None:
    squared = DrakeReachEnv(squared_distance=True)
    squared.reset(seed=5)
    obs, reward, *_ = squared.step(np.full(7, 0.5))
    assert reward == pytest.approx(-np.sum((squared.goal - fk.ee_position(obs[:7])) ** 2))


def test_one_step_from_rest_moves_each_joint_by_about_dq(env, fk) -> None:
    """From rest the critically damped loop (kp 400, omega 20/s) lags the 0.1 s ramp by
    dq exp(-omega T) = 13.5 % in continuous time, about 10 % at the 5 ms step; coupling and
    torque saturation add a few %. So: within 20 % of dq (and 5 mrad). dq is capped at the
    velocity limit x 0.1 s (joints 1, 2, 4 at max_val 0.2)."""
    rng = np.random.default_rng(6)
    for seed in (6, 8):
        env.reset(seed=seed)
        action = rng.choice([-1.0, 1.0], 7) * rng.uniform(0.3, 1.0, 7)
        q0 = env.joint_positions()
        obs, *_ = env.step(action)
        cap = fk.max_speed * PLAN_DURATION
        moved, dq = obs[:7] - q0, np.clip(env.max_val * action, -cap, cap)
        np.testing.assert_allclose(moved, dq, rtol=0.2, atol=5e-3)
        assert np.all(np.abs(moved) <= np.abs(dq) + 5e-3)  # lags, never overshoots in-step


def test_uncapped_moves_follow_max_val() -> None:
    free = DrakeReachEnv(respect_velocity_limits=False)
    free.reset(seed=6)
    q0 = free.joint_positions()
    moved = free.step(np.full(7, 0.9))[0][:7] - q0
    np.testing.assert_allclose(moved, 0.18, rtol=0.2)  # 0.18 > the 0.148 cap of joints 1, 2


def test_zero_action_holds_still(env) -> None:
    env.reset(seed=9)
    q0 = env.joint_positions()
    obs, *_ = env.step(np.zeros(7))
    np.testing.assert_allclose(obs[:7], q0, atol=1e-3)


def test_controller_sees_the_new_plan_at_once(env) -> None:
    """TrajectorySource caches by time; the env's SetTime must invalidate it (see _set_plan)."""
    env.reset(seed=10)
    sim, q0 = env._sim, env.joint_positions()
    t0 = sim.simulator.get_context().get_time()
    env._set_plan(t0, q0, q0 + 0.1)
    context = sim.plan.GetMyContextFromRoot(sim.simulator.get_context())
    desired = sim.plan.get_output_port().Eval(context)
    np.testing.assert_allclose(desired, np.concatenate([q0, np.full(7, 0.1 / PLAN_DURATION)]))


def test_joint_limits_hold_over_random_steps_at_the_limits(env, fk) -> None:
    """Targets stop 0.05 rad inside the limits; SAP's limit constraint (stiff, not rigid)
    catches the rest: over 40 seeds the worst case stayed 1 mrad inside, hence 1 mrad here."""
    env.reset(seed=11)
    rng = np.random.default_rng(11)
    push = rng.choice([-1.0, 1.0], 7)
    nearest = np.inf
    for k in range(60):
        action = push if k < 30 else np.where(rng.random(7) < 0.3, -push, push)
        q = env.step(action)[0][:7]
        assert np.all(q >= fk.low - 1e-3) and np.all(q <= fk.high + 1e-3), q
        nearest = min(nearest, np.min(np.minimum(q - fk.low, fk.high - q)))
    assert nearest < LIMIT_MARGIN  # the test did drive joints against their limits


@pytest.mark.parametrize("kind", ["raise", "nan"])
def test_injected_integration_failure_rebuilds_and_truncates(env, fk, kind) -> None:
    env.reset(seed=12)
    env.step(np.full(7, 0.5))
    before, old_sim = env.sim_failures, env._sim
    env._inject_failure(kind)
    obs, reward, terminated, truncated, info = env.step(np.full(7, 0.5))
    assert truncated and not terminated
    assert env.sim_failures == info["sim_failures"] == before + 1
    assert env._sim is not old_sim and np.all(np.isfinite(obs)) and np.isfinite(reward)
    obs, _ = env.reset(seed=13)
    assert np.max(np.abs(fk.ee_position(obs[:7]) - env.start_position)) <= IK_TOLERANCE + 1e-6
    obs, reward, _, truncated, info = env.step(np.full(7, -0.5))
    assert not truncated and info["sim_failures"] == before + 1
    assert reward == pytest.approx(-np.linalg.norm(env.goal - fk.ee_position(obs[:7])))


def test_unreachable_start_raises(env) -> None:
    with pytest.raises(RuntimeError, match="inverse kinematics"):
        env.solve_ik(np.array([3.0, 0.0, 0.5]))


def test_torchrl_specs() -> None:
    check_env_specs(make_env({"id": ENV_ID, "kwargs": {}}, seed=0))


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_tiny_training_run_finishes(algo, tmp_path):
    from sacrl.metrics import read_metrics
    from sacrl.run import train
    from tests.conftest import make_cfg

    cfg = make_cfg(f"algo={algo}", "env=drake_reach", "env.max_episode_steps=20")
    assert train(cfg, tmp_path)["status"] == "done"
    last = [r for r in read_metrics(tmp_path / "metrics.csv") if r["eval/return_mean"]][-1]
    assert 0.0 <= float(last["eval/is_success"]) <= 1.0 and float(last["eval/distance"]) > 0


# Rendering (render_mode="rgb_array", RenderEngineVtk through EGL) and sacrl.video.record.
W, H = 200, 120


@pytest.fixture(scope="module")
def render_env():
    env = gym.make(ENV_ID, render_mode="rgb_array", width=W, height=H)
    yield env
    env.close()


def test_render_metadata_and_frame(render_env) -> None:
    assert DrakeReachEnv.metadata["render_modes"] == ["rgb_array"]
    assert DrakeReachEnv.metadata["render_fps"] == round(1 / PLAN_DURATION) == 10
    render_env.reset(seed=0)
    frame = render_env.render()
    assert frame.shape == (H, W, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # not a blank image
    np.testing.assert_array_equal(render_env.render(), frame)  # same state, same image


def test_render_changes_when_the_arm_moves_and_with_the_goal(render_env) -> None:
    render_env.reset(seed=1)
    before = render_env.render().astype(int)
    for _ in range(3):
        render_env.step(np.full(7, 0.8))
    moved = render_env.render().astype(int)
    assert np.mean(np.any(moved != before, axis=-1)) > 0.01  # > 1 % of the pixels changed
    render_env.unwrapped.goal = render_env.unwrapped.goal + np.array([0.0, 0.3, 0.0])
    assert np.mean(np.any(render_env.render().astype(int) != moved, axis=-1)) > 0.005


def test_without_render_mode_nothing_is_built(env) -> None:
    assert env.render_mode is None and env._renderer is None
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_render_mode_does_not_change_the_episode(render_env, env) -> None:
    """Rendering reads the state only: the same seed and actions give the same observations."""
    obs_a, _ = render_env.reset(seed=2)
    obs_b, _ = env.reset(seed=2)
    np.testing.assert_array_equal(obs_a, obs_b)
    for action in np.random.default_rng(2).uniform(-1, 1, (3, 7)):
        render_env.render()
        np.testing.assert_array_equal(render_env.step(action)[0], env.step(action)[0])


def test_video_record_writes_an_mp4_of_the_episode(tmp_path) -> None:
    """A slow deterministic policy (joint moves of about 0.03 rad a step) that does not reach
    the goal from seed 3 within 6 steps: the episode is the full 6 steps, 7 frames."""
    import imageio.v3 as iio
    import torch
    from omegaconf import OmegaConf
    from tensordict.nn import TensorDictModule

    from sacrl.video import record

    env_cfg = OmegaConf.load(Path(__file__).parents[2] / "conf" / "env" / "drake_reach.yaml")
    env_cfg.max_episode_steps = steps = 6
    torch.manual_seed(0)
    linear = torch.nn.Linear(20, 7)
    with torch.no_grad():
        linear.weight.mul_(0.01)
        linear.bias.fill_(0.15)
    policy = TensorDictModule(linear, in_keys=["observation"], out_keys=["action"])
    path, ret, n_frames = record(env_cfg, policy, 3, tmp_path / "drake.mp4", W, H)
    assert n_frames == steps + 1 and ret < 0
    video = iio.imread(path)
    assert video.shape == (steps + 1, H, W, 3) and video.dtype == np.uint8
    assert np.abs(video[-1].astype(int) - video[0]).mean() > 0.5  # the arm moved


# Report 002's metric and task: terminate_on_success, mean_distance, min_goal_distance.
def test_success_terminates_only_with_terminate_on_success() -> None:
    for terminate in (True, False):
        env = DrakeReachEnv(terminate_on_success=terminate)
        env.reset(seed=14)
        env.goal = env.ee_position()  # at the goal: the next (still) step is a success
        _, _, terminated, truncated, info = env.step(np.zeros(7))
        assert info["is_success"] and terminated == terminate and not truncated


def test_mean_distance_is_the_mean_over_the_episodes_steps(env) -> None:
    """info["mean_distance"] after step t is the mean of the t distances after each step, so
    the episode's last step gives report 002's metric (-return / steps for reward -distance)."""
    _, info = env.reset(seed=15)
    assert info["mean_distance"] == info["distance"]  # no step yet: the distance now
    distances, rewards = [], []
    for action in np.random.default_rng(15).uniform(-1, 1, (8, 7)):
        _, reward, _, _, info = env.step(action)
        distances.append(info["distance"])
        rewards.append(reward)
        assert info["mean_distance"] == pytest.approx(np.mean(distances), rel=1e-12)
    assert info["mean_distance"] == pytest.approx(-np.mean(rewards), rel=1e-12)
    _, info = env.reset(seed=16)
    _, _, _, _, info = env.step(np.zeros(7))
    assert info["mean_distance"] == info["distance"]  # a new episode starts over


HARD = dict(workspace_low=(0.3, -0.6, 0.15), workspace_high=(0.6, 0.6, 0.7))


def test_goals_lie_at_least_min_goal_distance_from_the_start() -> None:
    env = DrakeReachEnv(min_goal_distance=0.9, **HARD)
    for seed in range(8):
        env.reset(seed=seed)
        assert np.linalg.norm(env.goal - env.start_position) > 0.9
        assert np.all(env.goal >= env.workspace_low) and np.all(env.goal <= env.workspace_high)
    with pytest.raises(ValueError, match="min_goal_distance"):
        DrakeReachEnv(min_goal_distance=0.8)  # the default box's diagonal is 0.78 m


def test_the_report_preset_is_the_hard_task_with_report_002s_td3() -> None:
    """conf/experiment/drake_reach_report.yaml: drake_td3's TD3, every episode its 75 steps,
    goals 0.9 m from the start in the wide box the random-policy measurement used."""
    from tests.conftest import make_cfg

    cfg = make_cfg("+experiment=drake_reach_report", tiny=False)
    td3 = make_cfg("+experiment=drake_td3", tiny=False)
    assert cfg.algo == td3.algo and cfg.total_frames == td3.total_frames
    kwargs = cfg.env.kwargs
    assert kwargs.terminate_on_success is False and cfg.env.max_episode_steps == 75
    assert kwargs.min_goal_distance == 0.9
    assert (tuple(kwargs.workspace_low), tuple(kwargs.workspace_high)) == (
        HARD["workspace_low"],
        HARD["workspace_high"],
    )
    assert cfg.env.info_keys == {"is_success": "max", "distance": "last", "mean_distance": "last"}
    default = make_cfg("env=drake_reach", tiny=False).env.kwargs
    assert default.terminate_on_success is True and default.min_goal_distance is None


def test_the_report_sac_preset_is_sac_on_the_same_task_budget_and_schedule() -> None:
    """conf/experiment/drake_reach_report_sac.yaml: learned temperature from 0.05, TD3's
    400-300 networks, lr, gamma and tau; every other key is drake_reach_report's."""
    from tests.conftest import make_cfg

    sac = make_cfg("+experiment=drake_reach_report_sac", tiny=False)
    td3 = make_cfg("+experiment=drake_reach_report", tiny=False)
    assert sac.algo._target_ == "sacrl.algos.sac.SAC"
    assert sac.algo.alpha_init == 0.05 and sac.algo.learn_alpha is True
    for key in ("hidden_sizes", "lr", "gamma", "tau"):
        assert sac.algo[key] == td3.algo[key], key
    assert {k: v for k, v in sac.items() if k != "algo"} == {
        k: v for k, v in td3.items() if k != "algo"
    }
    from sacrl.schema import validate

    validate(sac)  # no key of TD3's left in SAC's block


def test_the_report_preset_logs_report_002s_metric(tmp_path) -> None:
    from sacrl.metrics import read_metrics
    from sacrl.run import train
    from tests.conftest import make_cfg

    cfg = make_cfg("+experiment=drake_reach_report", "env.max_episode_steps=20")
    assert train(cfg, tmp_path)["status"] == "done"
    evals = [r for r in read_metrics(tmp_path / "metrics.csv") if r["eval/return_mean"]]
    for row in evals:  # episodes of 20 steps: the return is minus 20 mean distances
        mean_distance = float(row["eval/mean_distance"])
        assert mean_distance == pytest.approx(-float(row["eval/return_mean"]) / 20, rel=1e-5)
        assert float(row["eval/length_mean"]) == 20 and row["eval/is_success_max"] != ""


def random_success_rate(episodes: int, **kwargs) -> float:
    """Uniform random actions for 75 steps from seeded resets; success = the end effector came
    within success_tolerance at some step."""
    env = DrakeReachEnv(terminate_on_success=False, **kwargs)
    rng, hits = np.random.default_rng(0), 0
    for episode in range(episodes):
        env.reset(seed=episode)
        reached = False
        for _ in range(75):
            reached |= bool(env.step(rng.uniform(-1, 1, 7))[4]["is_success"])
        hits += reached
    return hits / episodes


@pytest.mark.slow
def test_a_random_policy_rarely_solves_the_report_task() -> None:
    """The measurement behind drake_reach_report.yaml's comment, on 200 seeded episodes
    (about 40 s): 1.5% (3 of 200) on the report task, 19% on the default task (the preset
    cites 1.6% and 2.5% of 1000 and 600 other seeded episodes, and 24% of 800)."""
    assert random_success_rate(200, min_goal_distance=0.9, **HARD) < 0.05
    assert random_success_rate(200) > 0.15
