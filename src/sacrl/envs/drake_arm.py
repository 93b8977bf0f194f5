"""The simulated arm of ``sacrl/DrakeReach-v0``: the plant from the bundled URDF and the
diagram one env step runs (plan -> inverse dynamics -> torque saturation -> plant).

One env step is a 0.1 s plan, a linear ramp from the measured joint positions to the target
with its constant velocity as feed-forward; the simulator advances 0.1 s while an
``InverseDynamicsController`` (kp 400, critically damped) tracks the ramp, its torques
saturated at the actuators' effort limits. pydrake is imported inside the functions, so
importing this module costs nothing without it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

URDF_PATH = Path(__file__).parent / "assets" / "iiwa14.urdf"
EE_FRAME = "iiwa_link_ee"
NUM_JOINTS = 7
PLAN_DURATION = 0.1  # s, one env step: a 0.1 s plan, as the study it comes from
TIME_STEP = 5e-3  # s, the discrete plant's step (5 ms integrates stably with the controller below)
KP = 400.0  # kp about 400 tracks the ramp; kd makes it critically damped


@dataclass
class Sim:
    """One diagram and its simulator; rebuilt whole after an integration failure."""

    simulator: Any
    plant: Any
    plant_context: Any
    plan: Any  # TrajectorySource: the desired [q, v] of the current 0.1 s plan
    ee_frame: Any


def load_arm(time_step: float = TIME_STEP, reflected_inertia: float = 0.0) -> Any:
    """The arm alone in a finalized MultibodyPlant; without a scene graph (no contact).

    The discrete plant keeps Drake's default SAP solver: it enforces the joint limits as
    constraints (TAMSI's penalty limits let a fast wrist pass them by 0.26 rad; it is only
    about 1.2 times faster here). ``reflected_inertia`` (kg m^2 at every joint) is for the
    controller's model only, see ``build_sim``.
    """
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(time_step)
    Parser(plant).AddModels(str(URDF_PATH))
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_mutable_joint_actuator(index)
        actuator.set_default_gear_ratio(1.0)
        actuator.set_default_rotor_inertia(reflected_inertia)
    plant.Finalize()
    return plant


def build_sim() -> Sim:
    """Ramp -> inverse dynamics (its own model of the arm) -> torque saturation -> plant."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.controllers import InverseDynamicsController
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import Saturation, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    builder = DiagramBuilder()
    plant = builder.AddSystem(load_arm(TIME_STEP))
    n = plant.num_velocities()
    # SAP applies joint damping d implicitly, so a torque meets the inertia M + h d: for the
    # light wrist (M ~ 1e-3, h d = 2.5e-3) that is 3.5 M and it lagged the plan 3.5 times
    # more than the other joints. The controller's model carries h d as reflected inertia,
    # which cancels that exactly in the discrete update.
    joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]
    damping = max(joint.default_damping_vector()[0] for joint in joints)  # 0.5 for all
    model = load_arm(TIME_STEP, reflected_inertia=TIME_STEP * damping)
    kp = np.full(n, KP)
    controller = builder.AddSystem(
        InverseDynamicsController(model, kp, np.zeros(n), 2.0 * np.sqrt(kp), False)
    )
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    limit = np.array([actuator.effort_limit() for actuator in actuators])
    saturation = builder.AddSystem(Saturation(-limit, limit))
    hold = PiecewisePolynomial.FirstOrderHold([0.0, PLAN_DURATION], np.zeros((n, 2)))
    plan = builder.AddSystem(TrajectorySource(hold, output_derivative_order=1))
    builder.Connect(plant.get_state_output_port(), controller.get_input_port_estimated_state())
    builder.Connect(plan.get_output_port(), controller.get_input_port_desired_state())
    builder.Connect(controller.get_output_port_control(), saturation.get_input_port())
    builder.Connect(saturation.get_output_port(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    return Sim(
        simulator=simulator,
        plant=plant,
        plant_context=plant.GetMyMutableContextFromRoot(root),
        plan=plan,
        ee_frame=plant.GetFrameByName(EE_FRAME),
    )
