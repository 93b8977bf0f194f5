"""Ant on report 004's own stairs, as its code builds them: a pyramid of boxes and a floating
target, Ant's +x forward reward and an absolute health range (``sacrl/AntStairsReport-v0``).

sacrl's ``stairs`` (``stairs.py``) is the stairs study's task made learnable; this is the
report's environment as its code has it (the sources of every number are in
conf/env/stairs_report.yaml), built on the stock Ant model through MjSpec, floor removed.

Geometry: ten boxes ``stair0`` .. ``stair9``, 0.2 m thick and 6 m wide (x in [-3, 3]),
stacked as a pyramid centred at (0, 10): box k spans z in [0.2 k, 0.2 k + 0.2] and y in
[k - 1, 21 - k], so the steps rise along +y from y = 0 and fall again after the top box
(y in [8, 12], top at z = 2). A static cube of edge 1 floats at (0, 10, 3), above the top
box. The ant starts as Ant does, torso at (0, 0, 0.75) facing +x, on ``stair0`` at the
riser of ``stair1``. MuJoCo's default (pyramidal) friction cone, as the report's model.

Observation (27): Ant's qpos without x and y, and qvel; no target, no contact forces.

Reward: +x velocity of the torso (across the stairs, not up them) times
``forward_reward_weight``, ``healthy_reward`` on every step (the terminating one included,
as Ant v4), minus ``ctrl_cost_weight`` * |a|^2, minus ``distance_penalty`` whenever the
horizontal distance from the torso to the cube grew during the step; no contact cost.
Health: finite state and ABSOLUTE torso height in [``healthy_min_z``, cube z +
``healthy_z_above_target``] = [0.2, 5], so on the stairs nothing ends an episode; falling off
them does.

Info per step: the torso's ``x_position``, ``y_position``, ``z_position``, ``stair_step`` (the
highest box k whose footprint the torso has been over this episode, 0 also off the stairs),
``distance_to_target`` (horizontal, as the penalty measures it) and ``torso_spread`` (as in
``stairs.py``).
"""

from __future__ import annotations

import copy

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco.ant_v5 import AntEnv

from sacrl.envs.batched import StepsMany, row
from sacrl.envs.stairs import Spread

ENV_ID = "sacrl/AntStairsReport-v0"
EPISODE_STEPS = 10_000
N_BOXES = 10
CENTRE = np.array([0.0, 10.0, 0.0])  # the pyramid's body
TARGET = np.array([0.0, 10.0, 3.0])
TARGET_HALF = 0.5
BOX_HALF_X, BOX_HALF_Z = 3.0, 0.1
RGBA = (0.8, 0.9, 0.8, 1.0)
# ant.xml's default geom class, which the report's boxes inherit, but collidable.
SURFACE = dict(contype=1, conaffinity=1, condim=3, friction=[1.0, 0.5, 0.5], margin=0.01)


def box(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Centre (world) and half-size of box ``stair{k}``: the pyramid's layer k."""
    centre = CENTRE + [0.0, 0.0, BOX_HALF_Z * (2 * k + 1)]
    return centre, np.array([BOX_HALF_X, 11.0 - k, BOX_HALF_Z])


def boxes_under(xy: np.ndarray) -> np.ndarray:
    """The highest box whose footprint holds each (x, y) row; 0 where there is none."""
    k = np.floor(11.0 - np.abs(xy[:, 1] - CENTRE[1])).astype(int)
    k = np.where(np.abs(xy[:, 0] - CENTRE[0]) <= BOX_HALF_X, k, 0)
    return np.clip(k, 0, N_BOXES - 1)


def build_spec(xml_file: str) -> mujoco.MjSpec:
    """The stock Ant model without its floor, plus the pyramid and the floating cube."""
    spec = mujoco.MjSpec.from_file(xml_file)
    spec.delete(spec.geom("floor"))
    pyramid = spec.worldbody.add_body(name="stairset", pos=CENTRE)
    for k in range(N_BOXES):
        centre, half = box(k)
        pyramid.add_geom(
            name=f"stair{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=centre - CENTRE,
            size=half,
            rgba=RGBA,
            **SURFACE,
        )
    target = spec.worldbody.add_body(name="target", pos=TARGET)
    target.add_geom(
        name="target", type=mujoco.mjtGeom.mjGEOM_BOX, size=[TARGET_HALF] * 3, rgba=RGBA, **SURFACE
    )
    return spec


class AntStairsReportEnv(StepsMany, AntEnv):
    """Ant-v5's model and reset on report 004's pyramid, with the report code's step."""

    def __init__(
        self,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 0.5,
        healthy_reward: float = 1.0,
        distance_penalty: float = 1.0,
        healthy_min_z: float = 0.2,
        healthy_z_above_target: float = 2.0,
        terminate_when_unhealthy: bool = True,
        reset_noise_scale: float = 0.1,
        **kwargs,
    ):
        settings = dict(
            forward_reward_weight=forward_reward_weight,
            ctrl_cost_weight=ctrl_cost_weight,
            healthy_reward=healthy_reward,
            terminate_when_unhealthy=terminate_when_unhealthy,
            reset_noise_scale=reset_noise_scale,
        )
        max_z = TARGET[2] + healthy_z_above_target
        super().__init__(
            frame_skip=5,  # fixed: TorchRL's GymEnv takes an env.kwargs.frame_skip as its own
            contact_cost_weight=0.0,
            healthy_z_range=(healthy_min_z, max_z),
            include_cfrc_ext_in_observation=False,
            **settings,
            **kwargs,
        )
        utils.EzPickle.__init__(
            self,
            distance_penalty=distance_penalty,
            healthy_min_z=healthy_min_z,
            healthy_z_above_target=healthy_z_above_target,
            **settings,
            **kwargs,
        )
        self._distance_penalty = float(distance_penalty)
        self._torso = self.model.body("torso").id
        self._stair_step = 0
        self._spread = Spread()

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Compile the MjSpec-edited model instead of loading ``xml_file`` as it is."""
        model = build_spec(self.fullpath).compile()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    @staticmethod
    def distances(xy: np.ndarray) -> np.ndarray:
        """Horizontal distance from each (x, y) row to the cube's centre."""
        gap = TARGET[:2] - xy
        return np.hypot(gap[:, 0], gap[:, 1])

    def healthy(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Finite state and absolute torso height within [min z, cube z + margin]."""
        min_z, max_z = self._healthy_z_range
        finite = np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1)
        return finite & (min_z <= qpos[:, 2]) & (qpos[:, 2] <= max_z)

    @property
    def is_healthy(self) -> bool:
        return bool(self.healthy(self.data.qpos[None], self.data.qvel[None])[0])

    def reward_terms(self, before, after, actions, healthy):
        """The report's reward from the torso's (x, y) before and after the step, one row
        per env: the distance penalty, then +x velocity and the healthy reward, less the
        control cost, summed in the code's order."""
        velocity = (after - before) / self.dt
        forward = self._forward_reward_weight * velocity[:, 0]
        grew = self.distances(after) > self.distances(before)
        away = np.where(grew, -self._distance_penalty, 0.0)
        survive = (healthy | self._terminate_when_unhealthy) * self._healthy_reward
        ctrl_cost = self._ctrl_cost_weight * np.square(actions).sum(-1)
        info = {
            "x_velocity": velocity[:, 0],
            "y_velocity": velocity[:, 1],
            "reward_forward": forward,
            "reward_away": away,
            "reward_survive": survive,
            "reward_ctrl": -ctrl_cost,
        }
        return (away + (forward + survive)) - ctrl_cost, info

    @staticmethod
    def step_many(envs: list[AntStairsReportEnv], actions: np.ndarray):
        """One step of each env in ``envs``: observations, rewards, terminations and info
        terms, one row per env (the physics per env, the rest once for the batch; the
        settings of ``envs[0]`` apply)."""
        n, first = len(envs), envs[0]
        model, torso = first.model, first._torso
        before, after = np.empty((n, 2)), np.empty((n, 2))
        qpos, qvel = np.empty((n, model.nq)), np.empty((n, model.nv))
        for i, env in enumerate(envs):
            model, data = env.model, env.data
            before[i] = data.xpos[torso, :2]
            data.ctrl[:] = actions[i]
            mujoco.mj_step(model, data, nstep=env.frame_skip)
            mujoco.mj_rnePostConstraint(model, data)  # as gymnasium's MujocoEnv does
            after[i], qpos[i], qvel[i] = data.xpos[torso, :2], data.qpos, data.qvel
        healthy = first.healthy(qpos, qvel)
        reward, info = first.reward_terms(before, after, actions, healthy)
        info.update(AntStairsReportEnv.stairs_info(envs, qpos, after))
        terminated = ~healthy if first._terminate_when_unhealthy else np.zeros(n, dtype=bool)
        return np.concatenate([qpos[:, 2:], qvel], axis=1), reward, terminated, info

    @staticmethod
    def stairs_info(envs: list[AntStairsReportEnv], qpos: np.ndarray, xy: np.ndarray) -> dict:
        """Torso position, highest box so far, distance to the cube (from the torso's
        ``xy``, as the penalty) and torso spread of each env after its step or reset."""
        under = boxes_under(qpos[:, :2])
        spread = np.empty(len(envs))
        for i, env in enumerate(envs):
            env._stair_step = max(env._stair_step, int(under[i]))
            spread[i] = env._spread.add(qpos[i, :2].copy())
        return {
            "x_position": qpos[:, 0].copy(),
            "y_position": qpos[:, 1].copy(),
            "z_position": qpos[:, 2].copy(),
            "stair_step": np.array([env._stair_step for env in envs]),
            "distance_to_target": AntStairsReportEnv.distances(xy),
            "torso_spread": spread,
        }

    def get_snapshot(self) -> dict:
        """MuJoCo state plus the episode's highest box and torso spread (plain values)."""
        spread = {"n": self._spread.n, "mean": self._spread.mean.copy(), "m2": self._spread.m2}
        return {"mjdata": copy.copy(self.data), "stair_step": self._stair_step, "spread": spread}

    def set_snapshot(self, state: dict) -> None:
        mujoco.mj_copyData(self.data, self.model, state["mjdata"])
        self._stair_step = int(state["stair_step"])
        spread = state["spread"]
        self._spread = Spread(int(spread["n"]), np.array(spread["mean"]), float(spread["m2"]))

    def reset_model(self) -> np.ndarray:
        self._stair_step = 0
        self._spread = Spread()
        return super().reset_model()

    def _get_reset_info(self) -> dict:
        qpos = self.data.qpos[None]
        xy = self.data.xpos[self._torso, :2][None]
        return row(AntStairsReportEnv.stairs_info([self], qpos, xy))


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=AntStairsReportEnv, max_episode_steps=EPISODE_STEPS)
