"""sacrl/DrakeReachAsReport-v0 (issue 38, report 002): each definition against the report's
code, SamirW/6-881-examples branch rl_sac, plan_runner/environment.py ("L" = its line;
env_utils = plan_runner/env_utils.py, main.py / TD3.py / sac.py at the repository's root,
same branch; TD3.py and the TD3 main.py as of commit 3a481e7, where rl_sac branched off)."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("pydrake")

from omegaconf import OmegaConf  # noqa: E402
from pydrake.math import RollPitchYaw  # noqa: E402
from pydrake.multibody.parsing import Parser  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from sacrl.envs import make_env  # noqa: E402
from sacrl.envs.drake_reach import URDF_PATH, DrakeReachEnv  # noqa: E402
from sacrl.envs.drake_reach_as_report import ENV_ID, DrakeReachAsReportEnv  # noqa: E402

CONF = Path(__file__).parents[2] / "conf"
# The report code's values, each where the code has it.
GOAL = np.array([0.85, 0.0, 0.31])  # L102: self.goal_position = np.array([0.85, 0, 0.31])
BOX_LOW, BOX_HIGH = np.array([0.05, -0.1, 0.5]), np.array([0.5, 0.1, 0.5])  # L151 uniform
MAX_ACTION = 0.1  # L108: max_action = np.ones(7) * 0.1 (Table I says 0.2)
SUCCESS = 0.1  # L133: if reward > -0.1: done = True
FAILURE = -50.0  # L129: return self._getObservation(), -50, True, None
STEPS = 75  # L113: self._max_episode_steps = 75
IK_TOL = 0.01  # env_utils L159-160: p_WQ0 -/+ 0.01
IK_ANGLE = 0.005 * np.pi  # env_utils L149: theta_bound = 0.005 * np.pi
GRIPPER = 0.114  # drake's ManipulationStation: the WSG "body" 0.114 m along iiwa_link_7's z
P_EQ = 0.09  # open_left_door_plans.py L29: point Q 0.09 m along the fingers (link 7's z)
PITCH = np.deg2rad(135)  # open_left_door_plans.py L32: R_WEa_ref = RollPitchYaw(0, 135 deg, 0)


@pytest.fixture(scope="module")
def env() -> DrakeReachAsReportEnv:
    return DrakeReachAsReportEnv()


class Kinematics:
    """Our own plant from the URDF: link 7's pose, not the env's points."""

    def __init__(self) -> None:
        self.plant = MultibodyPlant(0.0)
        Parser(self.plant).AddModels(str(URDF_PATH))
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.link7 = self.plant.GetFrameByName("iiwa_link_7")

    def pose7(self, q: np.ndarray):
        self.plant.SetPositions(self.context, q)
        return self.link7.CalcPoseInWorld(self.context)

    def point(self, q: np.ndarray, along_z: float) -> np.ndarray:
        return np.array(self.pose7(q).multiply(np.array([0.0, 0.0, along_z])))


@pytest.fixture(scope="module")
def fk() -> Kinematics:
    return Kinematics()


def test_registered_with_the_codes_75_steps() -> None:
    assert gym.spec(ENV_ID).max_episode_steps == STEPS


def test_the_defaults_are_the_codes_and_the_env_config_says_the_same() -> None:
    env_cfg = OmegaConf.load(CONF / "env" / "drake_reach_as_report.yaml")
    assert env_cfg.id == ENV_ID and env_cfg.max_episode_steps == STEPS
    k = env_cfg.kwargs
    assert (k.max_val, k.success_tolerance, k.failure_reward) == (MAX_ACTION, SUCCESS, FAILURE)
    assert list(k.goal) == list(GOAL) and k.respect_velocity_limits is False
    assert (list(k.start_low), list(k.start_high)) == (list(BOX_LOW), list(BOX_HIGH))
    import inspect

    defaults = {
        name: p.default
        for name, p in inspect.signature(DrakeReachAsReportEnv).parameters.items()
        if name in k
    }
    assert defaults.keys() == set(k)
    for name, value in defaults.items():
        assert np.array_equal(np.asarray(value), np.asarray(OmegaConf.to_container(k)[name]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_observation_is_the_7_joint_positions(env, seed) -> None:
    """L195-197: _getObservation returns GetIiwaPosition, the 7 joint positions only."""
    obs, _ = env.reset(seed=seed)
    assert obs.shape == (7,) == env.observation_space.shape
    np.testing.assert_array_equal(obs, env.joint_positions())
    for action in np.random.default_rng(seed).uniform(-1, 1, (3, 7)):
        obs = env.step(action)[0]
        assert obs.shape == (7,)
        np.testing.assert_array_equal(obs, env.joint_positions())


def test_the_goal_is_fixed_whatever_the_seed(env) -> None:
    """L102: one goal for every episode; the observation does not carry it."""
    starts = []
    for seed in (0, 3, 11, 12345):
        env.reset(seed=seed)
        np.testing.assert_array_equal(env.goal, GOAL)
        starts.append(env.start_position)
    assert len({tuple(s) for s in starts}) == 4  # the seeds do draw different starts


@pytest.mark.parametrize("seed", [0, 4, 5, 6, 7])
def test_start_puts_point_q_in_the_reports_box_with_the_reports_pitch(env, fk, seed) -> None:
    """L150-156 draw p_WQ uniform in the box; env_utils.GetConfiguration (L141-171) puts
    point Q within 0.01 m of it with the gripper within 0.9 degrees of pitch 135."""
    obs, info = env.reset(seed=seed)
    start = env.start_position
    assert np.all(start >= BOX_LOW) and np.all(start <= BOX_HIGH) and start[2] == 0.5
    q_point = fk.point(obs, GRIPPER + P_EQ)
    assert np.max(np.abs(q_point - start)) <= IK_TOL + 1e-6
    wanted = RollPitchYaw(0.0, PITCH, 0.0).ToRotationMatrix()
    angle = wanted.InvertAndCompose(fk.pose7(obs).rotation()).ToAngleAxis().angle()
    assert angle <= IK_ANGLE + 1e-6
    np.testing.assert_allclose(env._sim.plant.GetVelocities(env._sim.plant_context), 0.0)
    assert info["distance"] > SUCCESS and not info["is_success"]  # never starts at the goal


def test_reward_is_minus_the_gripper_bodys_distance_to_the_goal(env, fk) -> None:
    """L199-205: dist = norm(goal - gripper_frame's origin), reward = -dist."""
    env.reset(seed=8)
    for action in np.random.default_rng(8).uniform(-1, 1, (6, 7)):
        obs, reward, terminated, truncated, info = env.step(action)
        distance = np.linalg.norm(GOAL - fk.point(obs, GRIPPER))
        assert reward == pytest.approx(-distance, abs=1e-9)
        assert info["distance"] == pytest.approx(distance, abs=1e-9)
        assert terminated == (reward > -SUCCESS) and not truncated


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_an_action_of_one_moves_each_joint_by_the_codes_0_1_rad(env, monkeypatch, sign) -> None:
    """L108 and L121: the plan is JointSpacePlanRelative(delta_q=action), action in +-0.1;
    the env's a = +-1 is that 0.1. The commanded target is q + 0.1 exactly, except where
    sacrl's software limit (0.05 rad inside the joint's) stops it: the report's starts bend
    the elbow (joint 4) close to its limit. The arm gets most of the way in the step
    (sacrl's tracking lag, tests/envs/test_drake_reach.py)."""
    env.reset(seed=9)
    plans = []
    set_plan = env._set_plan
    monkeypatch.setattr(
        env, "_set_plan", lambda t0, q0, q1: plans.append((q0, q1)) or set_plan(t0, q0, q1)
    )
    q0 = env.joint_positions()
    obs = env.step(np.full(7, sign))[0]
    ((start, target),) = plans
    np.testing.assert_array_equal(start, q0)
    wanted = np.clip(q0 + sign * MAX_ACTION, env._q_low, env._q_high)
    np.testing.assert_allclose(target, wanted, rtol=0, atol=1e-12)
    assert np.sum(np.isclose(target - start, sign * MAX_ACTION, rtol=1e-12)) >= 6
    np.testing.assert_allclose(obs - q0, wanted - q0, rtol=0.2, atol=5e-3)
    q1 = env.joint_positions()
    env.step(np.full(7, 3.0 * sign))  # clipped to +-1 as the code's actor is to +-max_action
    wanted = np.clip(q1 + sign * MAX_ACTION, env._q_low, env._q_high)
    np.testing.assert_allclose(plans[-1][1], wanted, rtol=0, atol=1e-12)


@pytest.mark.parametrize("offset", [0.09, 0.11])
def test_success_terminates_within_0_1_m(env, offset) -> None:
    """L133: done when reward > -0.1. The goal is moved next to the hand for this test."""
    env.reset(seed=10)
    env.goal = env.ee_position() + np.array([0.0, offset, 0.0])
    _, reward, terminated, truncated, info = env.step(np.zeros(7))  # the arm holds still
    assert abs(info["distance"] - offset) < 5e-3
    assert terminated == (offset < SUCCESS) == (reward > -SUCCESS) == info["is_success"]
    assert not truncated
    env.reset(seed=10)
    np.testing.assert_array_equal(env.goal, GOAL)  # the next episode has the fixed goal again


class FailingSimulator:
    """The simulator, except that advancing it raises as a failed integration does."""

    def __init__(self, simulator) -> None:
        self._simulator = simulator

    def AdvanceTo(self, t):  # noqa: N802 (pydrake's name)
        raise RuntimeError("faked integration failure")

    def __getattr__(self, name):
        return getattr(self._simulator, name)


@pytest.mark.parametrize("how", ["patched_simulator", "injected_raise", "injected_nan"])
def test_a_failed_integration_gives_minus_50_and_ends_the_episode(how, fk) -> None:
    """L125-129: except: reset_sim = True; return obs, -50, True. Here the simulator is
    rebuilt at once (the code rebuilds it at the next reset, L146-148)."""
    env = DrakeReachAsReportEnv()
    env.reset(seed=11)
    env.step(np.full(7, 0.5))
    old = env._sim
    if how == "patched_simulator":
        env._sim.simulator = FailingSimulator(env._sim.simulator)
    else:
        env._inject_failure(how.removeprefix("injected_"))
    obs, reward, terminated, truncated, info = env.step(np.full(7, 0.5))
    assert reward == FAILURE and terminated and not truncated
    assert env.sim_failures == info["sim_failures"] == 1 and env._sim is not old
    assert obs.shape == (7,) and np.all(np.isfinite(obs))
    obs, _ = env.reset(seed=12)  # the rebuilt simulator runs the next episode
    obs, reward, terminated, truncated, _ = env.step(np.full(7, -0.5))
    assert reward == pytest.approx(-np.linalg.norm(GOAL - fk.point(obs, GRIPPER)))
    assert not truncated and env.sim_failures == 1


def test_an_episode_runs_75_steps_then_truncates() -> None:
    """L136-140: done at the 75th step without success; the report's TD3 stores it as not
    terminal (main.py L164), which is gymnasium's truncation."""
    env = gym.make(ENV_ID)
    env.reset(seed=13)
    for step in range(1, STEPS + 1):
        _, _, terminated, truncated, _ = env.step(np.zeros(7))  # holds still, 0.5 m away
        assert not terminated and truncated == (step == STEPS)
    env.close()


def test_torchrl_specs() -> None:
    env_cfg = OmegaConf.load(CONF / "env" / "drake_reach_as_report.yaml")
    check_env_specs(make_env(env_cfg, seed=0))


def test_sacrls_own_task_is_unchanged() -> None:
    """The variant adds an env; DrakeReach-v0 keeps its observation, goals and action."""
    own = DrakeReachEnv()
    obs, _ = own.reset(seed=0)
    assert obs.shape == (20,) and own.max_val == 0.2 and not np.array_equal(own.goal, GOAL)
    assert gym.spec("sacrl/DrakeReach-v0").max_episode_steps == STEPS


def test_the_td3_preset_is_table_i_as_the_code_ran_it_on_the_reports_task() -> None:
    from tests.conftest import make_cfg

    cfg = make_cfg("+experiment=drake_as_report_td3", tiny=False)
    table = make_cfg("+experiment=drake_td3", tiny=False)
    assert cfg.env.id == ENV_ID and cfg.env.kwargs.max_val == MAX_ACTION
    assert cfg.offpolicy.init_random_frames == 10_000  # main.py L40: start_timesteps 1e4
    assert (cfg.offpolicy.batch_size, cfg.offpolicy.buffer_size) == (100, 100_000)
    assert cfg.total_frames == 50_000 and cfg.eval.episodes == 20
    assert cfg.eval.every <= 5000 and 10_000 % cfg.eval.every == 0  # 1e4 is read off
    # main.py L160 and TD3.py L102-104 add the noises in radians to +-0.1 rad actions.
    noises = ("exploration_noise", "policy_noise", "noise_clip")
    assert [cfg.algo[k] * MAX_ACTION for k in noises] == pytest.approx([0.1, 0.2, 0.5])
    assert {k: v for k, v in cfg.algo.items() if k not in noises} == {
        k: v for k, v in table.algo.items() if k not in noises
    }


def test_the_sac_v_preset_has_a_fixed_temperature_and_the_codes_settings() -> None:
    from tests.conftest import make_cfg

    cfg = make_cfg("+experiment=drake_as_report_sac_v", tiny=False)
    a = cfg.algo
    assert a._target_ == "sacrl.algos.sac_v.SACV" and cfg.env.id == ENV_ID
    assert (a.alpha, a.reward_scale, a.hidden_sizes, a.lr) == (0.05, 1.0, [256, 256], 3e-4)
    assert (cfg.offpolicy.batch_size, cfg.total_frames, cfg.eval.episodes) == (256, 50_000, 20)
    assert cfg.eval.every <= 5000 and 10_000 % cfg.eval.every == 0
    for alpha in (0.01, 0.2):
        assert (
            make_cfg("+experiment=drake_as_report_sac_v", f"algo.alpha={alpha}").algo.alpha == alpha
        )


@pytest.mark.parametrize("experiment", ["drake_as_report_td3", "drake_as_report_sac_v"])
def test_a_tiny_run_of_each_preset_logs_the_reports_metric(experiment, tmp_path) -> None:
    from sacrl.metrics import read_metrics
    from sacrl.run import train
    from tests.conftest import make_cfg

    cfg = make_cfg(f"+experiment={experiment}", "env.max_episode_steps=10")
    assert train(cfg, tmp_path)["status"] == "done"
    evals = [r for r in read_metrics(tmp_path / "metrics.csv") if r["eval/return_mean"]]
    assert evals and all(0.0 < float(r["eval/mean_distance"]) < 1.5 for r in evals)
