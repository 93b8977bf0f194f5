"""The algorithms' configs (``conf/algo/*.yaml``): each key's type and range, and each
algorithm's own rules. Defaults live in the YAML files only; every key there is required here,
and a test checks that each model's keys are its constructor's arguments."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import Field, model_validator

from sacrl.schema.base import (
    Fraction,
    Layers,
    NonNegative,
    Open,
    Partial,
    Positive,
    PositiveInt,
    Strict,
    Target,
    bad,
)


class Algo(Strict):
    """What every algorithm node has: its constructor (Hydra builds it on the env)."""

    target: Target
    partial: Partial
    # runtime.seeds_per_process > 1: K seeds in one stacked update
    many_seeds: ClassVar[bool] = False


class Native(Algo):
    """sacrl's own off-policy algorithms, written for K >= 1 stacked seeds."""

    many_seeds: ClassVar[bool] = True
    hidden_sizes: Layers
    lr: Positive
    actor_lr: Positive | None  # None = lr
    critic_lr: Positive | None
    gamma: Fraction
    tau: Fraction


class SAC(Native):
    alpha_lr: Positive | None
    alpha_init: Positive
    learn_alpha: bool
    target_entropy: Literal["auto"] | float  # auto = -dim(A)


class SACV(Native):
    value_lr: Positive | None
    alpha: Positive
    reward_scale: Positive
    actor_q: Literal["min", "q1"]


class TD3(Native):
    policy_noise: NonNegative
    noise_clip: NonNegative
    policy_delay: PositiveInt
    exploration_noise: NonNegative
    max_val: Fraction


class Constructor(Open):
    """A ``_target_`` node handed to Hydra: its other keys are the target's arguments."""

    target: Target
    partial: Partial = Field(False)


class TorchRLLoss(Algo):
    """Any TorchRL ``LossModule`` run by the generic adapter; TorchRL checks the loss's own
    arguments when it builds it."""

    hidden_sizes: Layers
    lr: Positive
    gamma: Fraction
    tau: Fraction
    policy_delay: PositiveInt
    delayed: list[str]  # loss terms that step only every policy_delay-th update
    exploration: Constructor | None
    loss: Constructor
    networks: dict[str, Constructor]


class ES(Algo):
    """OpenAI-ES, run by the evolution loop."""

    loop: Literal["evolution"]
    seed: int
    population: PositiveInt
    hidden_sizes: Layers
    activation: Literal["tanh", "relu"]
    sigma: Positive
    sigma_decay: Fraction
    sigma_decay_every: PositiveInt
    sigma_min: NonNegative
    mirrored: bool
    fitness: Literal["centred_rank", "zscore", "raw"]
    optimizer: Literal["adam", "sgd"]
    lr: Positive
    momentum: NonNegative  # sgd only
    weight_decay: NonNegative
    obs_norm: bool
    backend: Literal["local", "ray"]
    workers: PositiveInt | None  # None = one per core (at most the population)
    lockstep_members: PositiveInt | None  # None = a worker's whole slice
    ray_address: str | None

    @model_validator(mode="after")
    def _members(self) -> ES:
        if self.mirrored and self.population % 2:
            rule = "mirrored noise needs an even population (members come in +eps/-eps pairs)"
            raise bad("population", self.population, rule)
        if self.workers is not None and self.workers > self.population:
            rule = f"more workers than members (algo.population={self.population})"
            raise bad("workers", self.workers, rule)
        return self


BY_TARGET: dict[str, type[Algo]] = {
    "sacrl.algos.sac.SAC": SAC,
    "sacrl.algos.sac_v.SACV": SACV,
    "sacrl.algos.td3.TD3": TD3,
    "sacrl.algos.torchrl_loss.TorchRLLoss": TorchRLLoss,
    "sacrl.algos.es.make_es": ES,
}


class Unknown(Algo):
    """A user's own algorithm (a ``_target_`` sacrl does not know): its constructor checks its
    arguments; ``loop: evolution`` hands it to the evolution loop."""

    model_config = Open.model_config


def loop_of(node: dict) -> str:
    """The loop that trains an algo node: ``loop: evolution`` goes to the evolution loop."""
    return "evolution" if node.get("loop") == "evolution" else "offpolicy"


def model_for(node: Any) -> type[Algo]:
    target = node.get("_target_") if isinstance(node, dict) else None
    return BY_TARGET.get(target, Unknown)
