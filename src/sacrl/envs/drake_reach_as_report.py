"""Report 002's own reach task on sacrl's arm: ``sacrl/DrakeReachAsReport-v0``.

``sacrl/DrakeReach-v0`` (``drake_reach.py``) is sacrl's task: goals drawn in a box and
observed. This is the task the report's public code trains on (SamirW/6-881-examples, branch
rl_sac, ``plan_runner/environment.py``; "L" below is a line of that file, "env_utils L" of
``plan_runner/env_utils.py`` on the same branch), on the same simulated arm and one-step
plans as DrakeReach-v0:

- the goal is FIXED at (0.85, 0, 0.31) m (L102, near the mouth of the station's cupboard)
  and not observed: the observation is the 7 joint positions only (L195-197);
- the action is a relative joint move of ``max_val * clip(a, -1, 1)``, max_val 0.1 rad
  (L108 ``max_action = np.ones(7) * 0.1``, the actor's ``max_action * tanh``; the report's
  Table I says 0.2) over one 0.1 s plan (L121), not capped at the velocity limits (the
  report's code has no cap; at 0.1 rad nothing would be capped anyway);
- reward ``-distance`` from the gripper's body frame origin to the goal (L199-205:
  ``gripper_frame``, the WSG "body" frame, welded 0.114 m along iiwa_link_7's z by
  drake's ManipulationStation, RollPitchYaw(pi/2, 0, pi/2));
- the episode terminates when ``reward > -0.1`` (L133), i.e. within 0.1 m, and runs at most
  75 steps (L113, L136-140);
- a simulation that fails to integrate gives reward -50 and ends the episode (L125-129; the
  report's TD3 stored it as terminal); here the simulator is rebuilt at once, as
  DrakeReach-v0 does, and ``info["sim_failures"]`` counts it;
- reset (L150-156) draws a point uniform in x 0.05-0.5, y -0.1-0.1, z = 0.5 and solves IK
  (env_utils L141-171) for point Q, 0.09 m beyond the gripper body along the fingers
  (0.204 m along link 7's z; ``p_EQ``, open_left_door_plans.py L29), within +-0.01 m of
  it, with the gripper pointing 45 degrees down and forward (``R_WEa_ref``, L32 there:
  RollPitchYaw(0, 135 deg, 0) for link 7, whose axes are Ea's), within 0.9 degrees; when IK
  fails a new point is drawn. So the box holds Q, and the end effector whose distance is
  the reward starts 0.09 m behind it, (-0.064, 0, +0.064). With that pitch only the far
  end of the box is reachable (x above about 0.40 m on sacrl's arm: nearer, the shoulder
  to wrist distance is shorter than the elbow's 120-degree limit allows), so starts lie
  there, 0.48-0.58 m from the goal; the report's loop redrew the same way. Its first IK
  guess, all zeros, is tried first; the nominal posture and one perturbation of it follow.

Not reproduced: the station's cupboard, so there is NO obstacle (the pydrake sacrl uses,
1.51, ships no ManipulationStation and no cupboard model, and sacrl's arm is a plant
without a scene graph or contact; adding both is more than this variant's hour), the WSG
gripper (its mass, fingers and collision), the station's arm model and controller (sacrl's
bare iiwa14 from ``assets/iiwa14.urdf`` under inverse dynamics, kp 400; the 2018 station
loaded its own iiwa model under inverse dynamics with kp 100, ki 1, kd 20) and the
report's cubic plan shape (sacrl ramps linearly). The start IK also keeps the joints 0.05
rad inside their limits, as sacrl's steps do. Integration failures are rare on sacrl's arm,
so the -50 is seldom seen.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from sacrl.envs.drake_reach import NOMINAL_Q, NUM_JOINTS, DrakeReachEnv
from sacrl.envs.drake_render import RENDER_HEIGHT, RENDER_WIDTH

ENV_ID = "sacrl/DrakeReachAsReport-v0"  # registered in drake_reach.py (no import needed)
GOAL = (0.85, 0.0, 0.31)  # m, L102
START_LOW, START_HIGH = (0.05, -0.1, 0.5), (0.5, 0.1, 0.5)  # m, point Q's box, L151
FAILURE_REWARD = -50.0  # L129
LINK7 = "iiwa_link_7"
GRIPPER_OFFSET = 0.114  # m along link 7's z: the WSG body frame (the reward's point)
Q_OFFSET = GRIPPER_OFFSET + 0.09  # m: point Q, p_EQ = 0.09 m along the fingers
GRIPPER_PITCH = np.deg2rad(135.0)  # R_WEa_ref = RollPitchYaw(0, 135 deg, 0); Ea = link 7
IK_TOLERANCE = 0.01  # m each axis, env_utils L159-160
IK_ANGLE = 0.005 * np.pi  # rad, env_utils L149
START_TRIES = 1000  # start draws before reset gives up (the report's code loops forever)
REPORT_IK_TRIES = 3  # first guesses: zeros, the nominal posture, one perturbation of it


class DrakeReachAsReportEnv(DrakeReachEnv):
    """Reach report 002's fixed goal from a start near the arm, seeing only joint angles."""

    def __init__(
        self,
        max_val: float = 0.1,
        success_tolerance: float = 0.1,
        goal: Sequence[float] = GOAL,
        start_low: Sequence[float] = START_LOW,
        start_high: Sequence[float] = START_HIGH,
        failure_reward: float = FAILURE_REWARD,
        respect_velocity_limits: bool = False,
        render_mode: str | None = None,
        width: int = RENDER_WIDTH,
        height: int = RENDER_HEIGHT,
    ) -> None:
        super().__init__(
            max_val=max_val,
            success_tolerance=success_tolerance,
            respect_velocity_limits=respect_velocity_limits,
            terminate_on_success=True,
            render_mode=render_mode,
            width=width,
            height=height,
        )
        self.fixed_goal = np.asarray(goal, dtype=np.float64)
        self.start_low = np.asarray(start_low, dtype=np.float64)
        self.start_high = np.asarray(start_high, dtype=np.float64)
        if self.fixed_goal.shape != (3,) or self.start_low.shape != (3,):
            raise ValueError("goal and start_low/high must be 3 values")
        if np.any(self.start_low > self.start_high):
            raise ValueError(f"start_low {start_low} must not exceed start_high {start_high}")
        self.failure_reward = float(failure_reward)
        self.goal = self.fixed_goal.copy()
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (NUM_JOINTS,), np.float64)

    def _point_on_link7(self, offset: float) -> np.ndarray:
        frame = self._sim.plant.GetFrameByName(LINK7)  # the sim is rebuilt after a failure
        pose = frame.CalcPoseInWorld(self._sim.plant_context)
        return np.array(pose.multiply(np.array([0.0, 0.0, offset])))

    def ee_position(self) -> np.ndarray:
        """The gripper body frame's origin, the point whose distance is the reward."""
        return self._point_on_link7(GRIPPER_OFFSET)

    def q_position(self) -> np.ndarray:
        """Point Q, the one the start's IK places in the start box."""
        return self._point_on_link7(Q_OFFSET)

    def _obs(self) -> np.ndarray:
        return self.joint_positions()

    def solve_report_ik(self, target: np.ndarray) -> np.ndarray | None:
        """env_utils.GetConfiguration: Q within IK_TOLERANCE of ``target`` and link 7 within
        IK_ANGLE of the 135-degree pitch; None when no guess converges.

        The report's first guess is all zeros (env_utils L167); from the straight-up arm
        SNOPT finds only a third of the reachable starts, so the nominal posture and one
        perturbation of it follow (drake_reach.solve_ik's guesses)."""
        from pydrake.math import RollPitchYaw, RotationMatrix
        from pydrake.multibody.inverse_kinematics import InverseKinematics
        from pydrake.solvers import Solve

        plant = self._ik_plant
        link7 = plant.GetFrameByName(LINK7)
        for attempt in range(REPORT_IK_TRIES):
            ik = InverseKinematics(plant)
            ik.AddOrientationConstraint(
                plant.world_frame(), RollPitchYaw(0.0, GRIPPER_PITCH, 0.0).ToRotationMatrix(),
                link7, RotationMatrix(), IK_ANGLE,
            )  # fmt: skip
            ik.AddPositionConstraint(
                link7, np.array([0.0, 0.0, Q_OFFSET]), plant.world_frame(),
                target - IK_TOLERANCE, target + IK_TOLERANCE,
            )  # fmt: skip
            q, prog = ik.q(), ik.get_mutable_prog()
            prog.AddBoundingBoxConstraint(self._q_low, self._q_high, q)
            if attempt == 0:
                guess = np.zeros(NUM_JOINTS)
            else:
                noise = 0.0 if attempt == 1 else self.np_random.uniform(-0.5, 0.5, NUM_JOINTS)
                guess = np.clip(NOMINAL_Q + noise, self._q_low, self._q_high)
            prog.SetInitialGuess(q, guess)
            result = Solve(prog)
            if result.is_success():
                return np.clip(result.GetSolution(q), self._q_low, self._q_high)
        return None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        gym.Env.reset(self, seed=seed)  # seeds np_random; DrakeReachEnv.reset draws goals
        for _ in range(START_TRIES):
            self.start_position = self.np_random.uniform(self.start_low, self.start_high)
            q = self.solve_report_ik(self.start_position)
            if q is not None:
                break
        else:
            raise RuntimeError(f"inverse kinematics failed for {START_TRIES} start draws")
        self._place(q)
        self.goal = self.fixed_goal.copy()
        self._distance_sum, self._steps = 0.0, 0
        return self._obs(), self._score(stepped=False)[1]

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        failures = self.sim_failures
        obs, reward, terminated, truncated, info = super().step(action)
        if self.sim_failures > failures:  # L125-129: reward -50 and done
            return obs, self.failure_reward, True, False, info
        return obs, reward, terminated, truncated, info
