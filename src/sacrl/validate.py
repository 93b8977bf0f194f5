"""Reject impossible config values before any work, with a message that names the key."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import torch
from hydra.utils import get_object
from omegaconf import DictConfig

from sacrl.envs.ant import validate_legs
from sacrl.errors import ConfigError
from sacrl.evaluation import REDUCTIONS

_POSITIVE = ("total_frames", "frames_per_batch", "batch_size", "buffer_size", "eval_episodes")
_NON_NEGATIVE = ("init_random_frames", "eval_every", "ckpt_every", "log_every", "utd_ratio")
_ALGO_POSITIVE = (
    "lr",
    "actor_lr",
    "critic_lr",
    "alpha_lr",
    "value_lr",
    "alpha_init",
    "alpha",
    "reward_scale",
    "policy_delay",
)
_ALGO_NON_NEGATIVE = ("policy_noise", "noise_clip", "exploration_noise")


def _check(ok: bool, key: str, value: Any, rule: str) -> None:
    if not ok:
        raise ConfigError(f"{key}={value!r} is invalid: {rule}")


def _numbers(cfg: DictConfig, keys, prefix: str, test: Callable[[float], bool], rule: str):
    for key in keys:
        value = cfg.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{prefix}{key}={value!r} is invalid: it must be a number")
        _check(test(value), prefix + key, value, rule)


def check_device(device: str) -> torch.device:
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as err:
        raise ConfigError(f"device={device!r} is invalid: {err}") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device={device!r} is invalid: CUDA is not available on this machine")
    if dev.type not in ("cpu", "cuda", "mps"):
        raise ConfigError(f"device={device!r} is invalid: use cpu, cuda or cuda:N")
    return dev


def _positive_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value > 0


def validate_env(cfg: DictConfig) -> None:
    """Worker count, the leg-disable schedule and the logged env infos."""
    workers = cfg.get("env_workers", 1)
    _check(_positive_int(workers), "env_workers", workers, "it must be an integer >= 1")
    _check(
        cfg.frames_per_batch % workers == 0,
        "frames_per_batch",
        cfg.frames_per_batch,
        f"not a multiple of env_workers={workers} (each worker steps frames_per_batch / N)",
    )
    limit = cfg.env.get("max_episode_steps")
    rule = "null (the env's own limit) or an integer >= 1: an episode must end"
    _check(limit is None or _positive_int(limit), "env.max_episode_steps", limit, rule)
    at = cfg.env.get("disable_at") or {}
    for key in ("frames", "episodes"):
        value = at.get(key)
        ok = value is None or _positive_int(value)
        _check(ok, f"env.disable_at.{key}", value, "it must be null or an integer > 0")
    both = at.get("frames") is not None and at.get("episodes") is not None
    _check(not both, "env.disable_at", dict(at), "set frames or episodes, not both")
    if "disabled_legs" in (cfg.env.get("kwargs") or {}):
        try:
            validate_legs(cfg.env.kwargs.disabled_legs)
        except ValueError as err:
            raise ConfigError(f"env.kwargs.{err}") from None
    for key, how in (cfg.env.get("info_keys") or {}).items():
        _check(how in REDUCTIONS, f"env.info_keys.{key}", how, f"use one of {list(REDUCTIONS)}")
    init = cfg.get("init_from")
    _check(init is None or isinstance(init, str), "init_from", init, "a run folder or .pt file")


def validate_es(cfg: DictConfig) -> None:
    """algo=es: population, noise, schedule and backend settings."""
    a = cfg.algo
    pop, workers = a.get("population"), a.get("workers")
    _check(_positive_int(pop), "algo.population", pop, "it must be an integer >= 1")
    _check(
        not (a.get("mirrored") and pop % 2),
        "algo.population",
        pop,
        "mirrored noise needs an even population (members come in +eps/-eps pairs)",
    )
    _numbers(a, ("sigma",), "algo.", lambda v: v > 0, "it must be > 0")
    _numbers(a, ("sigma_decay",), "algo.", lambda v: 0 < v <= 1, "it must be in (0, 1]")
    _numbers(
        a, ("sigma_min", "weight_decay", "momentum"), "algo.", lambda v: v >= 0, "it must be >= 0"
    )
    _check(workers is None or _positive_int(workers), "algo.workers", workers, "null or >= 1")
    _check(
        workers is None or workers <= pop,
        "algo.workers",
        workers,
        f"more workers than members (algo.population={pop})",
    )
    every = a.get("sigma_decay_every")
    _check(_positive_int(every), "algo.sigma_decay_every", every, "an integer >= 1")
    k = a.get("eval_every_generations")
    _check(_positive_int(k) or k == 0, "algo.eval_every_generations", k, "an integer >= 0")
    bs = a.get("lockstep_members")
    rule = "null or an integer >= 1"
    _check(bs is None or _positive_int(bs), "algo.lockstep_members", bs, rule)
    choices = {
        "backend": ("local", "ray"),
        "fitness": ("centred_rank", "zscore", "raw"),
        "optimizer": ("adam", "sgd"),
        "activation": ("tanh", "relu"),
    }
    for key, allowed in choices.items():
        _check(a.get(key) in allowed, f"algo.{key}", a.get(key), f"use one of {list(allowed)}")
    at = cfg.env.get("disable_at") or {}
    scheduled = any(at.get(k) is not None for k in ("frames", "episodes"))
    _check(not scheduled, "env.disable_at", dict(at), "algo=es has no mid-run leg switch")


def check_budget(total: int, per_batch: int) -> None:
    """The collector delivers whole batches, so a run ends at its budget exactly only when
    the budget is a whole number of them."""
    if per_batch <= 0 or total % per_batch == 0:
        return
    below, above = total // per_batch * per_batch, (total // per_batch + 1) * per_batch
    _check(
        False,
        "total_frames",
        total,
        f"not a multiple of frames_per_batch={per_batch}, so the run would stop at {above}; "
        f"use {below or above} or {above}",
    )


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError on the first impossible value."""
    es = cfg.algo.get("loop") == "evolution"
    if es:
        validate_es(cfg)
    _numbers(cfg, _POSITIVE, "", lambda v: v > 0, "it must be > 0")
    _numbers(cfg, _NON_NEGATIVE, "", lambda v: v >= 0, "it must be >= 0")
    _numbers(cfg.algo, _ALGO_POSITIVE, "algo.", lambda v: v > 0, "it must be > 0")
    _numbers(cfg.algo, _ALGO_NON_NEGATIVE, "algo.", lambda v: v >= 0, "it must be >= 0")
    _numbers(cfg.algo, ("gamma",), "algo.", lambda v: 0 < v <= 1, "it must be in (0, 1]")
    _numbers(cfg.algo, ("max_val",), "algo.", lambda v: 0 < v <= 1, "it must be in (0, 1]")
    _numbers(cfg.algo, ("tau",), "algo.", lambda v: 0 < v <= 1, "it must be in (0, 1]")
    _check(
        cfg.batch_size <= cfg.buffer_size,
        "batch_size",
        cfg.batch_size,
        f"larger than buffer_size={cfg.buffer_size}",
    )
    _check(
        cfg.init_random_frames <= cfg.total_frames or es,  # ES ignores the off-policy keys
        "init_random_frames",
        cfg.init_random_frames,
        f"larger than the budget total_frames={cfg.total_frames}",
    )
    _check(isinstance(cfg.seed, int), "seed", cfg.seed, "it must be an integer")
    if not es:
        check_budget(int(cfg.total_frames), int(cfg.frames_per_batch))
    precision = cfg.algo.get("precision", "fp32")
    _check(precision in ("fp32", "bf16"), "algo.precision", precision, "use fp32 or bf16")
    check_device(str(cfg.device))
    validate_eval_schedule(cfg, es)
    validate_env(cfg)
    validate_video(cfg)
    validate_seed_group(cfg)


def episode_limit(env_cfg: DictConfig) -> int:
    """The env's time limit as the ES rollouts take it: its config, else its registration."""
    if env_cfg.get("max_episode_steps"):
        return int(env_cfg.max_episode_steps)
    try:
        registered = gym.spec(str(env_cfg.get("id"))).max_episode_steps
    except gym.error.Error:
        registered = None
    return int(registered or 1000)


def validate_eval_schedule(cfg: DictConfig, es: bool) -> None:
    """An evaluation period the budget never reaches is refused (0, never, stays allowed)."""
    total = cfg.total_frames
    if not es:
        every = cfg.eval_every
        rule = f"longer than the budget total_frames={total}: no evaluation would run"
        _check(not every > total, "eval_every", every, rule + " (0 = never evaluate)")
        return
    k, pop, steps = cfg.algo.eval_every_generations, cfg.algo.population, episode_limit(cfg.env)
    most = pop * steps  # frames of a generation whose episodes all run to the time limit
    _check(
        total >= most,
        "total_frames",
        total,
        f"smaller than one generation: a generation takes up to algo.population {pop} x "
        f"{steps} max episode steps = {most} frames, and the run would not stop before one",
    )
    estimate, at_most = -(-total // most), -(-total // pop)  # ceil: the last may run over
    _check(
        k <= estimate,
        "algo.eval_every_generations",
        k,
        f"total_frames={total} gives an estimated {estimate} generations (at most "
        f"algo.population {pop} x {steps} max episode steps = {most} frames a generation; "
        f"up to {at_most} generations only if episodes end much sooner), fewer than {k}: "
        "no evaluation would run; lower it, raise total_frames, or 0 = never evaluate",
    )


def validate_seed_group(cfg: DictConfig) -> None:
    """``seeds_per_process=K``: K seeds in one process, for an algorithm that trains K seeds
    in one update (its ``_target_`` says so: ``many_seeds``)."""
    k = cfg.get("seeds_per_process", 1)
    _check(_positive_int(k), "seeds_per_process", k, "it must be an integer >= 1")
    if k == 1:
        return
    target = str(cfg.algo.get("_target_", ""))
    try:
        many = getattr(get_object(target), "many_seeds", False)
    except (ImportError, AttributeError, ValueError):
        many = False
    _check(
        many,
        "seeds_per_process",
        k,
        f"this run's algo ({target}) trains one seed a process; several seeds in one process "
        "are for the native algorithms (algo=sac, sac_v, td3); use 1, or a multirun over seed=",
    )


def validate_video(cfg: DictConfig) -> None:
    on = cfg.get("eval_video", False)
    _check(isinstance(on, bool), "eval_video", on, "true or false")
    size = cfg.get("video_size")
    if on or size is not None:
        ok = size is not None and len(size) == 2 and all(_positive_int(v) for v in size)
        shown = list(size) if size is not None else None
        _check(ok, "video_size", shown, "two integers >= 1: [width, height]")
