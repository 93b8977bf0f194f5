"""The run's config (``conf/config.yaml``): the keys every run has, those of the off-policy
loop, and the rules between keys. The algo node is checked by its own model
(``sacrl.schema.algos``), which the rules here read through the validation context."""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from sacrl.schema.algos import ES, Algo
from sacrl.schema.base import Count, Open, PositiveInt, Strict, bad
from sacrl.schema.envs import Env

DEVICE = re.compile(r"cpu|mps|cuda(:\d+)?")
Size = Annotated[list[PositiveInt], Field(min_length=2, max_length=2)]  # width, height


class Logger(Open):
    """A logger sacrl does not know: ``_target_`` names its class, the other keys are that
    class's arguments."""

    target: str = Field(alias="_target_")


class Plain(Strict):
    """``logger=none`` (metrics.csv is always written; the group adds loggers beside it): no
    settings."""


class TensorBoard(Strict):
    target: str | None = Field(None, alias="_target_")  # None: a sacrl 0.1 folder's node


class Wandb(Strict):
    target: str | None = Field(None, alias="_target_")
    project: str
    group: str | None  # None = the run's config without its seed (seeds group together)
    name: str | None  # None = the run's overrides
    mode: Literal["offline", "online", "disabled"]


LOGGERS: dict[str, type[Strict]] = {
    "csv": Plain,  # run folders from before logger=csv was removed (schema.moved) hold it
    "none": Plain,
    "tensorboard": TensorBoard,
    "wandb": Wandb,
}


class OffPolicy(Strict):
    """The off-policy loop's settings (``offpolicy.*``), in env frames."""

    log_every: Count  # 0 = never
    init_random_frames: Count
    frames_per_batch: PositiveInt
    utd_ratio: Annotated[float, Field(gt=0)]
    batch_size: PositiveInt
    buffer_size: PositiveInt


class Eval(Strict):
    """The deterministic evaluation (``eval.*``), read by both loops."""

    every: Count  # env frames; 0 = never
    episodes: PositiveInt
    video: bool
    video_size: Size


class Objective(Strict):
    """What the job returns to a sweeper (``objective.*``, ``sacrl.objective``)."""

    metric: str  # a metrics.csv column
    last: PositiveInt  # the mean of its last N values


class Runtime(Strict):
    """Where the run is placed (``runtime.*``, the ``runtime`` config group)."""

    device: str
    threads: PositiveInt | None  # None = the cores idle when the run starts
    env_workers: PositiveInt
    seeds_per_process: PositiveInt
    eval_helper: Literal["auto"] | bool  # a second process for the evaluation's episodes

    @field_validator("device")
    @classmethod
    def _device(cls, value: str) -> str:
        if not DEVICE.fullmatch(value):
            raise ValueError("use cpu, cuda, cuda:N or mps")
        return value


class Run(Strict):
    algo: dict[str, Any]  # checked by sacrl.schema.algos
    env: Env
    logger: dict[str, dict[str, Any]]  # checked by LOGGERS[name], else Logger
    seed: Annotated[int, Field(ge=0)]  # numpy and gymnasium seeds are unsigned
    total_frames: PositiveInt
    ckpt_every: Count  # 0 = never (a period of frames)
    ckpt_keep_every: Count = 0  # checkpoints kept at multiples of it (0 = none)
    progress: Literal["auto"] | bool
    resume: str | None
    branch: str | None = None
    init_from: str | None
    eval: Eval
    objective: Objective = Objective(metric="eval/return_mean", last=3)  # older folders lack it
    offpolicy: OffPolicy  # algo=es does not read it
    runtime: Runtime

    @model_validator(mode="after")
    def _rules(self, info: ValidationInfo) -> Run:
        algo: Algo = (info.context or {})["algo"]
        if isinstance(algo, ES) or (algo.model_extra or {}).get("loop") == "evolution":
            self._evolution(algo)
        else:
            self._off_policy(algo)
        if self.eval.every > self.total_frames:
            rule = (
                f"longer than the budget total_frames={self.total_frames}: no evaluation would "
                "run (0 = never evaluate)"
            )
            raise bad("eval.every", self.eval.every, rule)
        if self.runtime.seeds_per_process > 1 and not algo.many_seeds:
            rule = (
                f"this run's algo ({algo.target}) trains one seed a process; several seeds in "
                "one process are for the native algorithms (algo=sac, sac_v, td3); use 1, or a "
                "multirun over seed="
            )
            raise bad("runtime.seeds_per_process", self.runtime.seeds_per_process, rule)
        return self

    def _off_policy(self, algo: Algo) -> None:
        o, total = self.offpolicy, self.total_frames
        per_batch = o.frames_per_batch
        if o.batch_size > o.buffer_size:
            rule = f"larger than offpolicy.buffer_size={o.buffer_size}"
            raise bad("offpolicy.batch_size", o.batch_size, rule)
        if o.init_random_frames > total:
            rule = f"larger than the budget total_frames={total}"
            raise bad("offpolicy.init_random_frames", o.init_random_frames, rule)
        if per_batch > total:
            rule = f"larger than the budget total_frames={total}: the first batch ends the run"
            raise bad("offpolicy.frames_per_batch", per_batch, rule)
        if total % per_batch:
            below, above = total // per_batch * per_batch, (total // per_batch + 1) * per_batch
            rule = (
                f"not a multiple of offpolicy.frames_per_batch={per_batch}, so the run would "
                f"stop at {above}; use {below or above} or {above}"
            )
            raise bad("total_frames", total, rule)
        workers = self.runtime.env_workers
        if per_batch % workers:
            rule = (
                f"not a multiple of runtime.env_workers={workers} "
                "(each worker steps frames_per_batch / N)"
            )
            raise bad("offpolicy.frames_per_batch", per_batch, rule)

    def _evolution(self, algo: Algo) -> None:
        if self.env.switches_legs():
            raise bad(
                "env.disable_at",
                self.env.disable_at.model_dump(),
                "algo=es has no mid-run leg switch",
            )
        if not isinstance(algo, ES):
            return  # a user's own evolution algorithm: its keys are its own
        pop, steps, total = algo.population, self.env.limit(), self.total_frames
        if steps is None:
            steps = registered_limit(self.env.id)
        most = pop * steps  # frames of a generation whose episodes all run to the limit
        if total < most:
            rule = (
                f"smaller than one generation: a generation takes up to algo.population {pop} "
                f"x {steps} max episode steps = {most} frames, and the run would not stop "
                "before one"
            )
            raise bad("total_frames", total, rule)


def registered_limit(env_id: str) -> int:
    """The time limit gymnasium registers for an id sacrl does not know (1000 if none)."""
    import gymnasium as gym  # numpy, not torch: still fast

    try:
        limit = gym.spec(env_id).max_episode_steps
    except gym.error.Error:
        limit = None
    return int(limit or 1000)
