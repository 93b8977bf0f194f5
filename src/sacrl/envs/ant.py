"""Ant-v5 with legs that can be disabled, before or during training.

A disabled leg is handled as in published work (Nagabandi et al., "Learning to Adapt"): its
two motors get gear 0, so whatever the policy sends, no torque reaches the leg's joints
(``data.qfrc_actuator`` is 0 there; ``data.actuator_force`` is in actuator space and still
echoes the control, which is why the tests check the joint torque). The observation keeps its
shape and meaning, the control cost still counts the whole action, and the leg's geoms turn
red so videos show which leg is dead.

Legs are numbered 1-4 by the suffix of their joints in Ant's model (``hip_k``, ``ankle_k``);
the actuator order of ant.xml is hip_4, ankle_4, hip_1, ankle_1, hip_2, ankle_2, hip_3,
ankle_3. The mapping is read from the compiled model, not hard-coded. Hip positions in the
torso frame (Ant walks +x; gymnasium's body names do not follow that): leg 1 front_left_leg
(+x, +y), 2 front_right_leg (-x, +y), 3 back_leg (-x, -y), 4 right_back_leg (+x, -y).

A training loop disables legs mid-run with ``env.unwrapped.set_disabled_legs([1])`` (gymnasium
wrappers do not forward attributes; through TorchRL's ``GymEnv`` it is ``env._env.unwrapped``).
"""

from __future__ import annotations

import copy
from collections.abc import Iterable

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco.ant_v5 import AntEnv

from sacrl.envs.batched import StepsMany

ENV_ID = "sacrl/AntLegs-v0"
LEGS = (1, 2, 3, 4)
DISABLED_RGBA = np.array([0.9, 0.1, 0.1, 1.0])


def leg_actuators(model: mujoco.MjModel) -> dict[int, list[int]]:
    """Actuator indices of each leg, from the name of the joint each actuator drives."""
    legs: dict[int, list[int]] = {leg: [] for leg in LEGS}
    for i in range(model.nu):
        joint = model.joint(int(model.actuator_trnid[i, 0])).name  # e.g. "hip_4"
        legs[int(joint.rsplit("_", 1)[1])].append(i)
    return legs


def leg_geoms(model: mujoco.MjModel) -> dict[int, list[int]]:
    """Geom indices of each leg: every geom in the subtree that starts below the torso."""
    legs: dict[int, list[int]] = {}
    for leg in LEGS:
        hip_body = int(model.jnt_bodyid[model.joint(f"hip_{leg}").id])
        root = int(model.body_parentid[hip_body])  # e.g. "front_left_leg", a torso child
        bodies = {root}
        for b in range(model.nbody):  # parents precede children in a compiled model
            if int(model.body_parentid[b]) in bodies:
                bodies.add(b)
        legs[leg] = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies]
    return legs


def validate_legs(legs: Iterable[int] | None) -> tuple[int, ...]:
    """Sorted, de-duplicated leg numbers; a clear error naming the setting otherwise."""
    if legs is None:
        return ()
    if isinstance(legs, (int, str)) or not isinstance(legs, Iterable):
        raise ValueError(f"disabled_legs must be a list of leg numbers 1-4, got {legs!r}")
    legs = list(legs)
    for leg in legs:
        if isinstance(leg, (bool, np.bool_)) or not isinstance(leg, (int, np.integer)):
            raise ValueError(f"disabled_legs: leg numbers are integers 1-4, got {leg!r}")
        if int(leg) not in LEGS:
            raise ValueError(f"disabled_legs: leg numbers are 1-4, got {int(leg)}")
    return tuple(sorted({int(leg) for leg in legs}))


class AntLegsEnv(StepsMany, AntEnv):
    """Ant-v5 whose ``disabled_legs`` produce no torque; changeable at run time."""

    def __init__(self, disabled_legs: Iterable[int] | None = (), **kwargs):
        legs = validate_legs(disabled_legs)
        super().__init__(**kwargs)
        # AntEnv records only its own arguments; re-record so pickling keeps the legs.
        utils.EzPickle.__init__(self, disabled_legs=legs, **kwargs)
        self._leg_actuators = leg_actuators(self.model)
        self._leg_geoms = leg_geoms(self.model)
        self._gear = self.model.actuator_gear[:, 0].copy()
        self._rgba = self.model.geom_rgba.copy()
        self._disabled: tuple[int, ...] = ()
        self.set_disabled_legs(legs)
        self._main_body_id = self.model.body(self._main_body).id  # main_body: index or name
        self._step_dt = self.dt

    @property
    def disabled_legs(self) -> tuple[int, ...]:
        return self._disabled

    @property
    def working_legs(self) -> int:
        return len(LEGS) - len(self._disabled)

    def set_disabled_legs(self, legs: Iterable[int] | None) -> None:
        """Disable exactly ``legs`` (others are re-enabled); applies from the next step."""
        legs = validate_legs(legs)
        self.model.actuator_gear[:, 0] = self._gear
        self.model.geom_rgba[:] = self._rgba
        for leg in legs:
            self.model.actuator_gear[self._leg_actuators[leg], 0] = 0.0
            self.model.geom_rgba[self._leg_geoms[leg]] = DISABLED_RGBA
        self._disabled = legs

    def get_snapshot(self) -> dict:
        """MuJoCo state plus the disabled legs (gears live in the model, not in MjData)."""
        return {"mjdata": copy.copy(self.data), "disabled_legs": self._disabled}

    def set_snapshot(self, state: dict) -> None:
        mujoco.mj_copyData(self.data, self.model, state["mjdata"])
        self.set_disabled_legs(state["disabled_legs"])

    @staticmethod
    def step_many(envs: list[AntLegsEnv], actions: np.ndarray):
        """One Ant-v5 step of each env in ``envs`` (action ``actions[i]``): observations,
        rewards, terminations and the info terms as arrays with one row per env.

        The one definition of this env's step: ``step`` calls it for one env, ES's lockstep
        rollouts for many (``population.py``). Each env gets Ant-v5's simulation calls; the
        observation, reward, health and info are computed once for the batch, with the same
        arithmetic as gymnasium's ``AntEnv.step`` (a test compares them bit for bit). The
        envs share their settings (reward weights, health range, observation options):
        those of ``envs[0]`` apply; disabled legs are each env's own."""
        n, first = len(envs), envs[0]
        model = first.model
        body = first._main_body_id
        before, after = np.empty((n, 2)), np.empty((n, 2))
        qpos, qvel = np.empty((n, model.nq)), np.empty((n, model.nv))
        cfrc = np.empty((n, model.nbody, 6))
        for i, env in enumerate(envs):  # the per-member Python is kept to the physics calls
            model, data = env.model, env.data
            before[i] = data.xpos[body, :2]
            data.ctrl[:] = actions[i]
            mujoco.mj_step(model, data, nstep=env.frame_skip)
            mujoco.mj_rnePostConstraint(model, data)  # as gymnasium's MujocoEnv does
            after[i], qpos[i], qvel[i], cfrc[i] = (
                data.xpos[body, :2],
                data.qpos,
                data.qvel,
                data.cfrc_ext,
            )
        velocity = (after - before) / first._step_dt
        contact = np.clip(cfrc, *first._contact_force_range)
        parts = [qpos[:, 2:] if first._exclude_current_positions_from_observation else qpos, qvel]
        if first._include_cfrc_ext_in_observation:
            parts.append(contact[:, 1:].reshape(n, -1))
        obs = np.concatenate(parts, axis=1)
        min_z, max_z = first._healthy_z_range
        healthy = np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1)
        healthy &= (min_z <= qpos[:, 2]) & (qpos[:, 2] <= max_z)
        forward_reward = velocity[:, 0] * first._forward_reward_weight
        healthy_reward = healthy * first._healthy_reward
        ctrl_cost = first._ctrl_cost_weight * np.square(actions).sum(-1)
        contact_cost = first._contact_cost_weight * np.square(contact).reshape(n, -1).sum(-1)
        reward = (forward_reward + healthy_reward) - (ctrl_cost + contact_cost)
        info = {
            "x_position": qpos[:, 0],
            "y_position": qpos[:, 1],
            "distance_from_origin": np.sqrt(np.vecdot(qpos[:, :2], qpos[:, :2])),
            "x_velocity": velocity[:, 0],
            "y_velocity": velocity[:, 1],
            "reward_forward": forward_reward,
            "reward_ctrl": -ctrl_cost,
            "reward_contact": -contact_cost,
            "reward_survive": healthy_reward,
            "working_legs": np.array([env.working_legs for env in envs]),
        }
        terminated = ~healthy if first._terminate_when_unhealthy else np.zeros(n, dtype=bool)
        return obs, reward, terminated, info

    def _get_reset_info(self) -> dict:
        return {**super()._get_reset_info(), "working_legs": self.working_legs}


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=AntLegsEnv, max_episode_steps=1000)
