"""An arm reach: a 7-DOF iiwa-14-sized arm in pydrake, driven by relative joint moves.

The action is a relative joint move ``dq = max_val * clip(a, -1, 1)`` for the 7 joints. One
env step turns it into a 0.1 s plan, a linear ramp from the measured joint positions to the
target (clipped 0.05 rad inside the joint limits) with its constant velocity as feed-forward,
and advances the simulator by 0.1 s while an ``InverseDynamicsController`` (kp 400, critically
damped) tracks the ramp; the torques are saturated at the actuators' effort limits. From rest
a joint covers about 0.9 dq in the step (the loop's lag, 1 - exp(-2) in continuous time) and
finishes the rest early in the next one. With ``respect_velocity_limits`` (the default) a
move is also capped at velocity limit x 0.1 s per joint: at max_val 0.2 that caps joints 1, 2
and 4 at 0.148, 0.148 and 0.131 rad; at 0.1 nothing is capped. Uncapped,
random actions saturate the big joints' torques twice as often and the arm whips far past
its velocity limits.

Observation (20 values, float64): joint positions (7), joint velocities (7), the end-effector
position in the world (3) and the goal relative to the end effector, ``goal - ee`` (3). The
relative goal is the choice because the reward is a function of it alone, so a critic need
not learn a subtraction; the absolute goal is ``ee + (goal - ee)``, nothing is lost.

Reset samples a start end-effector position in a box in front of the arm (by default
0.4-0.7 m ahead, +-0.3 m across, 0.2-0.6 m high, well inside the 0.95 m reach
from the shoulder), solves inverse kinematics for it and samples a goal in the same box more
than ``min_goal_distance`` away (default ``success_tolerance``; a start with no such goal in
``GOAL_TRIES`` draws is drawn again). Reward: ``-distance`` (``-distance**2`` with
``squared_distance``); with ``terminate_on_success`` (the default) the episode terminates
within ``success_tolerance``, without it every episode runs to the time limit (75
steps by default). A simulator that fails to integrate is rebuilt from scratch (resetting it is not
enough), the episode ends truncated and ``info["sim_failures"]`` counts the failures
of this env.

Info: ``distance`` (now), ``is_success`` (within ``success_tolerance`` now), ``sim_failures``
and ``mean_distance``, the mean of the distances after each step of the episode so far (the
current distance before the first step): at the episode's last step, the episode's mean distance,
minus the return over the steps for the plain-distance reward.

pydrake is imported only when the env is built, so registering it costs nothing.

Rendering (``render_mode="rgb_array"``, ``width``/``height`` in pixels, for ``sacrl.video``):
Drake's ``RenderEngineVtk`` through EGL, headless (``drake_render.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from sacrl.envs.drake_arm import (
    EE_FRAME,
    NUM_JOINTS,
    PLAN_DURATION,
    URDF_PATH,  # noqa: F401  (the arm's model, for tests and tools)
    build_sim,
    load_arm,
)
from sacrl.envs.drake_render import RENDER_HEIGHT, RENDER_WIDTH, Renderer

ENV_ID = "sacrl/DrakeReach-v0"
# rad: targets stop this far inside the joint limits (software limits, as on a real arm), so
# the tracking overshoot of a fast move into a limit (up to 0.02 rad seen) stays inside them.
LIMIT_MARGIN = 0.05
IK_TOLERANCE = 1e-3  # m, half-width of the IK position box on each axis
IK_TRIES = 5
# An elbow-up posture with the end effector near the workspace centre, (0.62, 0, 0.42):
# the IK posture cost pulls towards it and the first IK guess starts from it.
NOMINAL_Q = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.0, 0.0])
GOAL_TRIES = 100  # goal draws for one start before the start is drawn again


def _require_pydrake() -> None:
    """Fail with the install command, not a bare ModuleNotFoundError deep in a build."""
    try:
        import pydrake  # noqa: F401
    except ImportError as err:
        raise ImportError(
            "sacrl/DrakeReach-v0 needs pydrake, which is not installed: pip install drake "
            "(in a sacrl checkout: pip install -e '.[drake]')"
        ) from err


class DrakeReachEnv(gym.Env):
    """Move the arm's end effector to a goal with relative joint moves."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1.0 / PLAN_DURATION))}

    def __init__(
        self,
        max_val: float = 0.2,
        success_tolerance: float = 0.1,
        squared_distance: bool = False,
        workspace_low: Sequence[float] = (0.4, -0.3, 0.2),
        workspace_high: Sequence[float] = (0.7, 0.3, 0.6),
        respect_velocity_limits: bool = True,
        terminate_on_success: bool = True,
        min_goal_distance: float | None = None,
        render_mode: str | None = None,
        width: int = RENDER_WIDTH,
        height: int = RENDER_HEIGHT,
    ) -> None:
        _require_pydrake()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.max_val = float(max_val)
        self.success_tolerance = float(success_tolerance)
        self.squared_distance = bool(squared_distance)
        self.terminate_on_success = bool(terminate_on_success)
        self.workspace_low = np.asarray(workspace_low, dtype=np.float64)
        self.workspace_high = np.asarray(workspace_high, dtype=np.float64)
        far = success_tolerance if min_goal_distance is None else min_goal_distance
        self.min_goal_distance = float(far)
        self._check_settings()
        self.action_space = gym.spaces.Box(-1.0, 1.0, (NUM_JOINTS,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2 * NUM_JOINTS + 6,), np.float64)
        self.sim_failures = 0
        self._sim = build_sim()
        self._ik_plant = load_arm(0.0)
        self._q_low = self._sim.plant.GetPositionLowerLimits() + LIMIT_MARGIN
        self._q_high = self._sim.plant.GetPositionUpperLimits() - LIMIT_MARGIN
        self._dq_cap = np.inf
        if respect_velocity_limits:
            self._dq_cap = self._sim.plant.GetVelocityUpperLimits() * PLAN_DURATION
        self.start_position = np.zeros(3)
        self.goal = np.zeros(3)
        self._distance_sum, self._steps = 0.0, 0  # this episode's, for mean_distance
        self._fail_next: str | None = None
        self.render_mode = render_mode
        self._renderer = None
        if render_mode == "rgb_array":
            self._renderer = Renderer(width, height, self.success_tolerance)

    def _check_settings(self) -> None:
        if self.max_val <= 0 or self.success_tolerance <= 0:
            raise ValueError(
                f"max_val, success_tolerance must be > 0: {self.max_val}, {self.success_tolerance}"
            )
        low, high = self.workspace_low, self.workspace_high
        if low.shape != (3,) or np.any(low >= high):
            raise ValueError("workspace_low/high must be 3 values with low < high")
        diagonal = float(np.linalg.norm(high - low))
        if not 0 <= self.min_goal_distance < 0.9 * diagonal:  # else hardly a pair is that far
            raise ValueError(
                f"min_goal_distance must be in [0, {0.9 * diagonal:.3f}) (0.9 x the workspace "
                f"diagonal), got {self.min_goal_distance}"
            )

    def render(self) -> np.ndarray | None:
        """The current pose as an (height, width, 3) uint8 image; None without render_mode."""
        if self._renderer is None:
            gym.logger.warn("render() without render_mode='rgb_array' returns None")
            return None
        return self._renderer.render(self.joint_positions(), self.goal)

    def close(self) -> None:
        self._renderer = None
        super().close()

    def joint_positions(self) -> np.ndarray:
        return self._sim.plant.GetPositions(self._sim.plant_context).copy()

    def ee_position(self) -> np.ndarray:
        pose = self._sim.ee_frame.CalcPoseInWorld(self._sim.plant_context)
        return np.array(pose.translation())

    def _obs(self) -> np.ndarray:
        plant, context = self._sim.plant, self._sim.plant_context
        ee = self.ee_position()
        q, v = plant.GetPositions(context), plant.GetVelocities(context)
        return np.concatenate([q, v, ee, self.goal - ee])

    def _score(self, stepped: bool = True) -> tuple[float, dict[str, Any]]:
        """Reward and info now; ``stepped``: after a step, which mean_distance counts."""
        distance = float(np.linalg.norm(self.goal - self.ee_position()))
        reward = -(distance**2) if self.squared_distance else -distance
        if stepped:
            self._distance_sum += distance
            self._steps += 1
        info = {
            "distance": distance,
            "is_success": distance < self.success_tolerance,
            "sim_failures": self.sim_failures,
            "mean_distance": self._distance_sum / self._steps if self._steps else distance,
        }
        return reward, info

    def _place(self, q: np.ndarray, t0: float = 0.0) -> None:
        """Put the arm at rest at ``q`` with a plan that holds it there."""
        self._sim.simulator.get_mutable_context().SetTime(t0)
        self._sim.plant.SetPositions(self._sim.plant_context, q)
        self._sim.plant.SetVelocities(self._sim.plant_context, np.zeros(NUM_JOINTS))
        self._set_plan(t0, q, q)
        self._sim.simulator.Initialize()

    def _set_plan(self, t0: float, q0: np.ndarray, q1: np.ndarray) -> None:
        """Linear ramp q0 -> q1 over [t0, t0 + 0.1 s]; its slope is the feed-forward velocity."""
        from pydrake.trajectories import PiecewisePolynomial

        knots = np.column_stack([q0, q1])
        self._sim.plan.UpdateTrajectory(
            PiecewisePolynomial.FirstOrderHold([t0, t0 + PLAN_DURATION], knots)
        )
        # The source's output is cached by time only; setting the time (even to the same
        # value) invalidates it, so the controller sees the new plan from t0 on.
        self._sim.simulator.get_mutable_context().SetTime(t0)

    def _sample_workspace(self) -> np.ndarray:
        return self.np_random.uniform(self.workspace_low, self.workspace_high)

    def solve_ik(self, target: np.ndarray) -> np.ndarray:
        """Joint positions putting the end effector within IK_TOLERANCE of ``target``.

        Position constraint plus a posture cost towards NOMINAL_Q (SNOPT); the first guess is
        the nominal posture, the retries perturb it. Raises RuntimeError if none converges.
        """
        from pydrake.multibody.inverse_kinematics import InverseKinematics
        from pydrake.solvers import Solve

        plant = self._ik_plant
        for attempt in range(IK_TRIES):
            ik = InverseKinematics(plant)
            ik.AddPositionConstraint(
                plant.GetFrameByName(EE_FRAME), np.zeros(3), plant.world_frame(),
                target - IK_TOLERANCE, target + IK_TOLERANCE,
            )  # fmt: skip
            q, prog = ik.q(), ik.get_mutable_prog()
            prog.AddBoundingBoxConstraint(self._q_low, self._q_high, q)
            prog.AddQuadraticErrorCost(np.eye(NUM_JOINTS), NOMINAL_Q, q)
            noise = 0.0 if attempt == 0 else self.np_random.uniform(-0.5, 0.5, NUM_JOINTS)
            prog.SetInitialGuess(q, np.clip(NOMINAL_Q + noise, self._q_low, self._q_high))
            result = Solve(prog)
            if result.is_success():
                return np.clip(result.GetSolution(q), self._q_low, self._q_high)
        raise RuntimeError(f"inverse kinematics failed {IK_TRIES} times for {target}")

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        goal = None
        while goal is None:
            self.start_position = self._sample_workspace()
            self._place(self.solve_ik(self.start_position))
            goal = self._sample_goal(self.start_position)
        self.goal = goal
        self._distance_sum, self._steps = 0.0, 0
        return self._obs(), self._score(stepped=False)[1]

    def _sample_goal(self, start: np.ndarray) -> np.ndarray | None:
        """A goal more than ``min_goal_distance`` from ``start``; None when GOAL_TRIES draws
        found none (a start near the workspace's centre may have none that far)."""
        for _ in range(GOAL_TRIES):
            goal = self._sample_workspace()
            if np.linalg.norm(goal - start) > self.min_goal_distance:
                return goal
        return None

    def _advance(self, t: float) -> bool:
        """Advance to ``t``; False if the integration raised or left a non-finite state."""
        fail, self._fail_next = self._fail_next, None
        try:
            if fail == "raise":
                raise RuntimeError("injected integration failure")
            self._sim.simulator.AdvanceTo(t)
        except RuntimeError:
            return False
        if fail == "nan":  # SetPositions refuses NaN; write the state vector itself
            self._sim.plant_context.get_mutable_discrete_state_vector().SetFromVector(
                np.full(2 * NUM_JOINTS, np.nan)
            )
        state = self._sim.plant.GetPositionsAndVelocities(self._sim.plant_context)
        return bool(np.all(np.isfinite(state)))

    def _inject_failure(self, kind: str = "raise") -> None:
        """Test hook: make the next step's integration fail ("raise" or "nan")."""
        if kind not in ("raise", "nan"):
            raise ValueError(f"kind must be 'raise' or 'nan', got {kind!r}")
        self._fail_next = kind

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        dq = self.max_val * np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        dq = np.clip(dq, -self._dq_cap, self._dq_cap)
        q0 = self.joint_positions()
        t0 = self._sim.simulator.get_context().get_time()
        self._set_plan(t0, q0, np.clip(q0 + dq, self._q_low, self._q_high))
        if not self._advance(t0 + PLAN_DURATION):
            # Rebuild, not reset, and resume from the last good configuration.
            self.sim_failures += 1
            self._sim = build_sim()
            self._place(np.clip(q0, self._q_low, self._q_high), t0)
            reward, info = self._score()
            return self._obs(), reward, False, True, info
        reward, info = self._score()
        terminated = self.terminate_on_success and bool(info["is_success"])
        return self._obs(), reward, terminated, False, info


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point="sacrl.envs.drake_reach:DrakeReachEnv", max_episode_steps=75)
# Report 002's own task (fixed goal, joint-angle observation): drake_reach_as_report.py.
AS_REPORT_ID = "sacrl/DrakeReachAsReport-v0"
if AS_REPORT_ID not in gym.registry:
    gym.register(
        AS_REPORT_ID,
        entry_point="sacrl.envs.drake_reach_as_report:DrakeReachAsReportEnv",
        max_episode_steps=75,  # environment.py L113 _max_episode_steps = 75
    )
