"""Ant on a flight of stairs with a target block at the top, built with MjSpec.

Geometry (defaults: the stairs study's model, see conf/env/stairs.yaml): ``n_steps`` solid
boxes, ``rise`` high and ``tread`` deep, ``stair_width`` wide, rising along +y. The first
riser is ``start_distance`` in front of the ant, which starts at the origin on a landing
(top at z = 0, ``landing_length`` deep) because the floor is removed by default
(``keep_floor=True`` keeps it and drops the landing).
The top step is a platform ``top_length`` deep; a static, collidable cube of edge
``target_size`` rests at its centre. The ant's torso is turned 90 degrees about z so that Ant's
own "forward" (+x of its body) faces up the stairs. Friction uses an elliptic cone (see
``build_spec``: with Ant's pyramidal cone the feet slip on boxes but not on the plane).

Observation (27 + 3 = 30 by default): Ant-v5's proprioception (torso z, torso quaternion,
8 joint angles, 14 velocities; no contact forces unless ``include_cfrc_ext_in_observation``)
followed by the target centre minus the torso position, in the world frame. Ant's observation
leaves out x and y, so without those 3 values the agent could not know where the target is or
how high it still has to climb; the quaternion already gives the heading to turn it into a
direction in the body frame.

Reward: Ant's healthy reward, control cost and (off by default, as in Ant v4) contact cost;
the forward term is the decrease of the horizontal distance to the target per second, times
``forward_reward_weight`` (a +x forward reward would pay for walking past stairs that rise
along +y); plus ``-distance_penalty`` whenever that distance grew during the step.
Health uses the torso height above the surface under the torso (top of the step below it, the
landing, or 0 elsewhere), so the top step is healthy and falling off the stairs is not.
Episodes end when unhealthy (as Ant) and, with ``terminate_at_target``, at the target.

``step_many`` steps several envs at once (ES's lockstep rollouts): the physics per env, the
rest once for the batch; ``step`` is ``step_many`` on one env (``batched.StepsMany``).

Info per step: ``stair_step`` (highest step the torso has been over this episode, 0 = not on
the stairs yet, ``n_steps`` = top), ``reached_target`` (torso centre within
``reach_threshold`` of the cube), ``distance_to_target`` (the horizontal one above) and
``torso_spread``, a measure of exploration: the RMS distance of the torso's (x, y) positions
visited so far this episode (the reset position included) from their mean,
sqrt(var x + var y) in m, so an episode's last step gives the whole episode's spread.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco.ant_v5 import AntEnv
from gymnasium.spaces import Box

from sacrl.envs.batched import StepsMany, row

ENV_ID = "sacrl/AntStairs-v0"
STEP_RGBA = (0.55, 0.6, 0.7, 1.0)
TARGET_RGBA = (0.9, 0.75, 0.1, 1.0)


@dataclass(frozen=True)
class Stairs:
    """The staircase's dimensions and the geometry questions the env asks of them."""

    n_steps: int = 10
    rise: float = 0.2
    tread: float = 1.0
    width: float = 6.0
    start_distance: float = 1.0
    top_length: float = 4.0
    landing_length: float = 2.0
    target_size: float = 1.0

    def __post_init__(self) -> None:
        if (
            isinstance(self.n_steps, bool)
            or not isinstance(self.n_steps, (int, np.integer))
            or self.n_steps < 1
        ):
            raise ValueError(f"env.kwargs.n_steps must be an integer >= 1, got {self.n_steps!r}")
        for name in ("rise", "tread", "width", "top_length", "landing_length", "target_size"):
            if not getattr(self, name) > 0:
                raise ValueError(f"env.kwargs.{name} must be > 0, got {getattr(self, name)!r}")
        if not self.start_distance >= 0:
            raise ValueError(f"env.kwargs.start_distance must be >= 0, got {self.start_distance}")
        if self.target_size > min(self.top_length, self.width):
            raise ValueError(f"env.kwargs.target_size {self.target_size} does not fit the top step")

    def step_front(self, k: int) -> float:
        """y of the riser of step k (1-based)."""
        return self.start_distance + (k - 1) * self.tread

    def step_box(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Centre and half-size of step k: a solid box from z = 0 up to k * rise."""
        depth = self.top_length if k == self.n_steps else self.tread
        top = k * self.rise
        centre = np.array([0.0, self.step_front(k) + depth / 2, top / 2])
        return centre, np.array([self.width / 2, depth / 2, top / 2])

    def landing_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre and half-size of the landing the ant starts on (top at z = 0)."""
        half_depth = (self.landing_length + self.start_distance) / 2
        centre = np.array([0.0, self.start_distance - half_depth, -self.rise / 2])
        return centre, np.array([self.width / 2, half_depth, self.rise / 2])

    @property
    def target_centre(self) -> np.ndarray:
        """The cube rests on the middle of the top step."""
        y = self.step_front(self.n_steps) + self.top_length / 2
        return np.array([0.0, y, self.n_steps * self.rise + self.target_size / 2])

    def step_index(self, x: float, y: float) -> int:
        """Which step (1..n_steps) lies under (x, y); 0 for the landing or nothing."""
        end = self.step_front(self.n_steps) + self.top_length
        if abs(x) > self.width / 2 or not self.start_distance <= y < end:
            return 0
        return min(self.n_steps, int((y - self.start_distance) // self.tread) + 1)

    def steps_under(self, qpos: np.ndarray) -> np.ndarray:
        """``step_index`` under each torso (qpos rows)."""
        return np.array([self.step_index(x, y) for x, y in qpos[:, :2].tolist()], dtype=int)

    def surface_height(self, x: float, y: float) -> float:
        """Height of the stairs under (x, y); 0 on the landing, the floor or over nothing."""
        return self.step_index(x, y) * self.rise


@dataclass
class Spread:
    """Running spread of 2-D points (Welford): ``m2`` sums squared distances from the mean."""

    n: int = 0
    mean: np.ndarray = field(default_factory=lambda: np.zeros(2))
    m2: float = 0.0

    def add(self, point: np.ndarray) -> float:
        """Add a point; the RMS distance of all points so far from their mean."""
        self.n += 1
        delta = point - self.mean
        self.mean = self.mean + delta / self.n
        self.m2 += float(delta @ (point - self.mean))
        return math.sqrt(max(self.m2, 0.0) / self.n)


def build_spec(xml_file: str, stairs: Stairs, keep_floor: bool) -> mujoco.MjSpec:
    """The stock Ant model plus stairs, landing and target, edited through MjSpec."""
    spec = mujoco.MjSpec.from_file(xml_file)
    world = spec.worldbody
    floor = spec.geom("floor")
    if floor is not None and not keep_floor:
        spec.delete(floor)

    def box(name: str, centre: np.ndarray, half: np.ndarray, rgba: tuple) -> None:
        # ant.xml's default class sets conaffinity 0; world geoms must collide with the ant.
        world.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=centre,
            size=half,
            rgba=rgba,
            contype=1,
            conaffinity=1,
            condim=3,
        )

    if not keep_floor:
        box("landing", *stairs.landing_box(), STEP_RGBA)
    for k in range(1, stairs.n_steps + 1):
        box(f"stair_{k}", *stairs.step_box(k), STEP_RGBA)
    half = np.full(3, stairs.target_size / 2)
    box("target", stairs.target_centre, half, TARGET_RGBA)
    # Box contacts get world-aligned friction pyramids, so Ant's diagonal legs slide on a box
    # where they hold on the floor plane (zero-action stance 0.38 m vs 0.56 m); an elliptic
    # cone makes friction isotropic, and box and plane then agree (0.56 m both).
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    torso = spec.body("torso")
    torso.quat = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]  # face +y
    return spec


class AntStairsEnv(StepsMany, AntEnv):
    """Ant-v5 climbing towards a target block at the top of a flight of stairs."""

    def __init__(
        self,
        n_steps: int = 10,
        rise: float = 0.2,
        tread: float = 1.0,
        stair_width: float = 6.0,
        start_distance: float = 1.0,
        top_length: float = 4.0,
        landing_length: float = 2.0,
        target_size: float = 1.0,
        keep_floor: bool = False,
        distance_penalty: float = 1.0,
        reach_threshold: float = 0.75,
        terminate_at_target: bool = False,
        include_cfrc_ext_in_observation: bool = False,
        contact_cost_weight: float = 0.0,
        **kwargs,
    ):
        # ``stair_width``, not ``width``: MujocoEnv's ``width`` is the render width.
        dims = dict(n_steps=n_steps, rise=rise, tread=tread)
        dims.update(start_distance=start_distance, top_length=top_length)
        dims.update(landing_length=landing_length, target_size=target_size)
        self.stairs = Stairs(width=stair_width, **dims)
        self._keep_floor = bool(keep_floor)
        self._distance_penalty = float(distance_penalty)
        self._reach_threshold = float(reach_threshold)
        self._terminate_at_target = bool(terminate_at_target)
        self._stair_step = 0
        self._spread = Spread()
        ant_kwargs = dict(
            include_cfrc_ext_in_observation=include_cfrc_ext_in_observation,
            contact_cost_weight=contact_cost_weight,
            **kwargs,
        )
        super().__init__(**ant_kwargs)
        utils.EzPickle.__init__(
            self,
            stair_width=stair_width,
            **dims,
            keep_floor=keep_floor,
            distance_penalty=distance_penalty,
            reach_threshold=reach_threshold,
            terminate_at_target=terminate_at_target,
            **ant_kwargs,
        )
        self._target = self.stairs.target_centre
        size = self.observation_space.shape[0] + 3
        self.observation_space = Box(low=-np.inf, high=np.inf, shape=(size,), dtype=np.float64)
        self.observation_structure["target"] = 3

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Compile the MjSpec-edited model instead of loading ``xml_file`` as it is."""
        model = build_spec(self.fullpath, self.stairs, self._keep_floor).compile()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def distances(self, qpos: np.ndarray) -> np.ndarray:
        """Horizontal distance from each torso (qpos rows) to the target's centre."""
        gap = self._target[:2] - qpos[:, :2]
        return np.hypot(gap[:, 0], gap[:, 1])

    def distance_to_target(self) -> float:
        return float(self.distances(self.data.qpos[None])[0])

    def reached(self, qpos: np.ndarray) -> np.ndarray:
        """Whether each torso centre is within ``reach_threshold`` of the target cube."""
        half = self.stairs.target_size / 2
        gap = np.maximum(np.abs(qpos[:, :3] - self._target) - half, 0.0)
        return np.sqrt(np.square(gap).sum(1)) <= self._reach_threshold

    def reached_target(self) -> bool:
        return bool(self.reached(self.data.qpos[None])[0])

    def healthy(self, qpos: np.ndarray, qvel: np.ndarray, under: np.ndarray) -> np.ndarray:
        """Finite state and torso height above the surface under it (``under``: the step
        under each torso) within Ant's range."""
        height = qpos[:, 2] - under * self.stairs.rise
        min_z, max_z = self._healthy_z_range
        finite = np.isfinite(qpos).all(1) & np.isfinite(qvel).all(1)
        return finite & (min_z <= height) & (height <= max_z)

    @property
    def is_healthy(self) -> bool:
        qpos = self.data.qpos[None]
        return bool(self.healthy(qpos, self.data.qvel[None], self.stairs.steps_under(qpos))[0])

    def reward_terms(
        self,
        before: np.ndarray,
        after: np.ndarray,
        actions: np.ndarray,
        healthy: np.ndarray,
        contact: np.ndarray,
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Ant's terms with progress toward the target as the forward term, plus the penalty;
        one row per env: distances before and after the step, actions, health, clipped
        contact forces [n, nbody, 6]."""
        progress = self._forward_reward_weight * (before - after) / self.dt
        penalty = -self._distance_penalty * (after > before)
        survive = healthy * self._healthy_reward
        ctrl_cost = (self._ctrl_cost_weight * np.square(actions).sum(-1)).astype(np.float64)
        contact_sq = np.square(contact).reshape(len(contact), -1).sum(-1)
        contact_cost = (self._contact_cost_weight * contact_sq).astype(np.float64)
        info = {
            "reward_forward": progress,
            "reward_away": penalty,
            "reward_ctrl": -ctrl_cost,
            "reward_contact": -contact_cost,
            "reward_survive": survive,
        }
        return progress + penalty + survive - ctrl_cost - contact_cost, info

    @staticmethod
    def step_many(envs: list[AntStairsEnv], actions: np.ndarray):
        """One step of each env in ``envs`` (action ``actions[i]``): observations, rewards,
        terminations and info terms, one row per env. The one definition of the stairs
        step: ``step`` calls it for one env, ES's lockstep rollouts for many
        (``population.py``). The physics runs per env (Ant-v5's calls), the rest once for the
        batch. The envs share their settings (those of ``envs[0]`` apply)."""
        n, first = len(envs), envs[0]
        model = first.model
        qpos, qvel = np.empty((n, model.nq)), np.empty((n, model.nv))
        cfrc = np.empty((n, model.nbody, 6))
        start = np.empty((n, model.nq))
        for i, env in enumerate(envs):  # the per-env Python is kept to the physics calls
            model, data = env.model, env.data
            start[i] = data.qpos
            data.ctrl[:] = actions[i]
            mujoco.mj_step(model, data, nstep=env.frame_skip)
            mujoco.mj_rnePostConstraint(model, data)  # as gymnasium's MujocoEnv does
            qpos[i], qvel[i], cfrc[i] = data.qpos, data.qvel, data.cfrc_ext
        before, after = first.distances(start), first.distances(qpos)
        under = first.stairs.steps_under(qpos)
        healthy = first.healthy(qpos, qvel, under)
        contact = np.clip(cfrc, *first._contact_force_range)
        reward, info = first.reward_terms(before, after, actions, healthy, contact)
        info.update(AntStairsEnv.stairs_info(envs, qpos, after, under))
        terminated = ~healthy if first._terminate_when_unhealthy else np.zeros(n, dtype=bool)
        if first._terminate_at_target:
            terminated = terminated | info["reached_target"]
        return first.observations(qpos, qvel, contact), reward, terminated, info

    @staticmethod
    def stairs_info(envs: list[AntStairsEnv], qpos, distance, under) -> dict:
        """Position, highest step so far, target reached, distance and torso spread of each
        env's episode, after its step (or reset) to ``qpos`` (``under``: the step under
        each torso)."""
        first = envs[0]
        spread = np.empty(len(envs))
        for i, env in enumerate(envs):
            env._stair_step = max(env._stair_step, int(under[i]))
            spread[i] = env._spread.add(qpos[i, :2].copy())
        return {
            "x_position": qpos[:, 0].copy(),
            "y_position": qpos[:, 1].copy(),
            "stair_step": np.array([env._stair_step for env in envs]),
            "reached_target": first.reached(qpos),
            "distance_to_target": distance,
            "torso_spread": spread,
        }

    def observations(self, qpos: np.ndarray, qvel: np.ndarray, contact: np.ndarray):
        """Ant-v5's observation of each row, then the target centre minus the torso."""
        parts = [qpos[:, 2:] if self._exclude_current_positions_from_observation else qpos, qvel]
        if self._include_cfrc_ext_in_observation:
            parts.append(contact[:, 1:].reshape(len(qpos), -1))
        return np.concatenate([*parts, self._target - qpos[:, :3]], axis=1)

    def get_snapshot(self) -> dict:
        """MuJoCo state plus the episode's highest step and torso spread, so a resumed
        episode reports the same."""
        spread = {"n": self._spread.n, "mean": self._spread.mean.copy(), "m2": self._spread.m2}
        return {"mjdata": copy.copy(self.data), "stair_step": self._stair_step, "spread": spread}

    def set_snapshot(self, state: dict) -> None:
        """Plain values only (a checkpoint loads no classes of sacrl's)."""
        mujoco.mj_copyData(self.data, self.model, state["mjdata"])
        self._stair_step = int(state["stair_step"])
        spread = state["spread"]
        self._spread = Spread(int(spread["n"]), np.array(spread["mean"]), float(spread["m2"]))

    def _get_obs(self) -> np.ndarray:
        data = self.data
        contact = np.clip(data.cfrc_ext, *self._contact_force_range)
        return self.observations(data.qpos[None], data.qvel[None], contact[None])[0]

    def reset_model(self) -> np.ndarray:
        self._stair_step = 0
        self._spread = Spread()
        return super().reset_model()

    def _get_reset_info(self) -> dict:
        qpos = self.data.qpos[None]
        under = self.stairs.steps_under(qpos)
        return row(AntStairsEnv.stairs_info([self], qpos, self.distances(qpos), under))


if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point=AntStairsEnv, max_episode_steps=1000)
