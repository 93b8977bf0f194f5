"""The env configs (``conf/env/*.yaml``): the node every env has, and the constructor
arguments (``env.kwargs``) of sacrl's own gymnasium ids. A kwarg left out takes the env's own
default (so these fields default to "not given", never to a value); a test checks each name
against the constructor it goes to, and each episode limit against the registration."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field, model_validator

from sacrl.schema.base import NonNegative, Positive, PositiveInt, Strict, bad

NOT_GIVEN: Any = None  # the default of a kwarg: absent, so the env's own default applies
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
Point = Annotated[list[float], Field(min_length=3, max_length=3)]
LEGS = (1, 2, 3, 4)  # the Ant's legs, as sacrl.envs.ant numbers them
Leg = Literal[1, 2, 3, 4]
Reduction = Literal["max", "min", "last"]  # over an episode's steps (sacrl.evaluation)


class Kwargs(Strict):
    """Constructor arguments of a registered env; ``episode_limit`` is its registration's."""

    episode_limit: ClassVar[int]


class MujocoKwargs(Kwargs):
    xml_file: str = NOT_GIVEN
    frame_skip: PositiveInt = NOT_GIVEN
    default_camera_config: dict[str, Any] = NOT_GIVEN


class AntKwargs(MujocoKwargs):
    """gymnasium's Ant-v5 arguments."""

    episode_limit: ClassVar[int] = 1000
    forward_reward_weight: float = NOT_GIVEN
    ctrl_cost_weight: NonNegative = NOT_GIVEN
    contact_cost_weight: NonNegative = NOT_GIVEN
    healthy_reward: float = NOT_GIVEN
    main_body: int | str = NOT_GIVEN
    terminate_when_unhealthy: bool = NOT_GIVEN
    healthy_z_range: Pair = NOT_GIVEN
    contact_force_range: Pair = NOT_GIVEN
    reset_noise_scale: NonNegative = NOT_GIVEN
    exclude_current_positions_from_observation: bool = NOT_GIVEN
    include_cfrc_ext_in_observation: bool = NOT_GIVEN


class AntLegsKwargs(AntKwargs):
    disabled_legs: list[Leg] | None = NOT_GIVEN  # leg numbers 1-4 that produce no torque


class StairsKwargs(AntKwargs):
    n_steps: PositiveInt = NOT_GIVEN
    rise: NonNegative = NOT_GIVEN
    tread: Positive = NOT_GIVEN
    stair_width: Positive = NOT_GIVEN
    start_distance: NonNegative = NOT_GIVEN
    top_length: Positive = NOT_GIVEN
    landing_length: NonNegative = NOT_GIVEN
    target_size: Positive = NOT_GIVEN
    keep_floor: bool = NOT_GIVEN
    distance_penalty: NonNegative = NOT_GIVEN
    reach_threshold: Positive = NOT_GIVEN
    terminate_at_target: bool = NOT_GIVEN


class StairsReportKwargs(Kwargs):
    """Report 004's stairs as its code has them: the arguments its constructor names."""

    episode_limit: ClassVar[int] = 10_000
    forward_reward_weight: float = NOT_GIVEN
    ctrl_cost_weight: NonNegative = NOT_GIVEN
    healthy_reward: float = NOT_GIVEN
    distance_penalty: NonNegative = NOT_GIVEN
    healthy_min_z: float = NOT_GIVEN
    healthy_z_above_target: float = NOT_GIVEN
    terminate_when_unhealthy: bool = NOT_GIVEN
    reset_noise_scale: NonNegative = NOT_GIVEN


class ReacherKwargs(MujocoKwargs):
    """gymnasium's Reacher-v5 arguments and sacrl's success tolerance."""

    episode_limit: ClassVar[int] = 50
    tolerance: Positive | None = NOT_GIVEN  # None = no success flag
    reward_dist_weight: float = NOT_GIVEN
    reward_control_weight: float = NOT_GIVEN


class DrakeReachKwargs(Kwargs):
    episode_limit: ClassVar[int] = 75
    max_val: Positive = NOT_GIVEN
    success_tolerance: Positive = NOT_GIVEN
    squared_distance: bool = NOT_GIVEN
    workspace_low: Point = NOT_GIVEN
    workspace_high: Point = NOT_GIVEN
    respect_velocity_limits: bool = NOT_GIVEN
    terminate_on_success: bool = NOT_GIVEN
    min_goal_distance: NonNegative | None = NOT_GIVEN
    render_mode: str | None = NOT_GIVEN
    width: PositiveInt = NOT_GIVEN
    height: PositiveInt = NOT_GIVEN

    @model_validator(mode="after")
    def _box(self) -> DrakeReachKwargs:
        low, high = self.workspace_low, self.workspace_high
        if (
            low is not None
            and high is not None
            and any(a >= b for a, b in zip(low, high, strict=True))
        ):
            raise bad("workspace_high", high, f"each entry must exceed workspace_low={low}")
        return self


class DrakeReachAsReportKwargs(Kwargs):
    """Report 002's own task (sacrl.envs.drake_reach_as_report): a fixed goal, a start box."""

    episode_limit: ClassVar[int] = 75
    max_val: Positive = NOT_GIVEN
    success_tolerance: Positive = NOT_GIVEN
    goal: Point = NOT_GIVEN
    start_low: Point = NOT_GIVEN
    start_high: Point = NOT_GIVEN
    failure_reward: float = NOT_GIVEN
    respect_velocity_limits: bool = NOT_GIVEN
    render_mode: str | None = NOT_GIVEN
    width: PositiveInt = NOT_GIVEN
    height: PositiveInt = NOT_GIVEN

    @model_validator(mode="after")
    def _box(self) -> DrakeReachAsReportKwargs:
        low, high = self.start_low, self.start_high
        if (
            low is not None
            and high is not None
            and any(a > b for a, b in zip(low, high, strict=True))
        ):
            raise bad("start_high", high, f"no entry may be below start_low={low}")
        return self


KWARGS: dict[str, type[Kwargs]] = {
    "sacrl/AntLegs-v0": AntLegsKwargs,
    "sacrl/AntStairs-v0": StairsKwargs,
    "sacrl/AntStairsReport-v0": StairsReportKwargs,
    "sacrl/Reacher-v0": ReacherKwargs,
    "sacrl/DrakeReach-v0": DrakeReachKwargs,
    "sacrl/DrakeReachAsReport-v0": DrakeReachAsReportKwargs,
}


class DisableAt(Strict):
    """When ``kwargs.disabled_legs`` become disabled mid-run (null = from the start)."""

    frames: PositiveInt | None = None
    episodes: PositiveInt | None = None

    @model_validator(mode="after")
    def _one(self) -> DisableAt:
        if self.frames is not None and self.episodes is not None:
            both = {"frames": self.frames, "episodes": self.episodes}
            raise bad("", both, "set frames or episodes, not both")
        return self


class Env(Strict):
    name: str
    id: str = Field(min_length=1)  # a gymnasium id
    kwargs: dict[str, Any]  # checked by KWARGS[id] where sacrl knows the id
    max_episode_steps: PositiveInt | None  # None = the registration's limit
    disable_at: DisableAt | None = NOT_GIVEN
    info_keys: dict[str, Reduction] | None = NOT_GIVEN  # logged per episode: eval/<key>

    def limit(self) -> int | None:
        """Steps an episode lasts at most: this config's, else the registration's (None:
        an id sacrl does not know, read from gymnasium by the caller)."""
        if self.max_episode_steps is not None:
            return self.max_episode_steps
        model = KWARGS.get(self.id)
        return model.episode_limit if model is not None else None

    def switches_legs(self) -> bool:
        at = self.disable_at
        return at is not None and (at.frames is not None or at.episodes is not None)
