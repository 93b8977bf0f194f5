"""What a run folder's config allows: whether a folder holds a run, the config a resume
continues (the saved one with the command line's overrides), which keys a resume may change,
and the record of each resume. Config files only, no torch: the job checks these before
anything is imported or written."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sacrl.errors import ConfigError

RESUMES = "resumes.jsonl"
# What a resume may change: the budget, the periods, loggers, progress, threads, where the
# evaluation runs (eval_overlap, eval_split) and how many processes ES's population is
# spread over (its generations do not depend on it: tests/test_es_loop.py). Anything else
# would make the folder's results a mix of two configs. A dotted name allows that key
# alone, a plain one its subtree.
RESUMABLE = ("total_frames", "log_every", "eval_every", "ckpt_every", "logger", "progress",
             "threads", "eval_overlap", "eval_split", "algo.workers")  # fmt: skip
NOT_SETTINGS = ("resume", "init_from")  # the command's own keys, not the run's


# The off-policy loop's keys, which folders written before they moved under ``offpolicy``
# (sacrl 0.1 and 0.2) have at the top of their config.
OFFPOLICY_KEYS = ("init_random_frames", "frames_per_batch", "utd_ratio", "batch_size",
                  "buffer_size", "env_workers")  # fmt: skip


# Keys added since, with the value that runs as folders written before them ran.
ADDED = {"eval_overlap": False, "offpolicy.collect_overlap": False, "eval_split": False}


def current_layout(cfg: DictConfig) -> DictConfig:
    """A saved config in today's layout: top-level off-policy keys moved under ``offpolicy``
    (nothing else of an old folder's config has moved), and keys added since filled in
    (``ADDED``)."""
    old = [k for k in OFFPOLICY_KEYS if k in cfg]
    if old:
        moved = OmegaConf.create({k: v for k, v in cfg.items() if k not in OFFPOLICY_KEYS})
        moved.offpolicy = {k: cfg[k] for k in old}
        cfg = moved
    missing = {k: v for k, v in ADDED.items() if OmegaConf.select(cfg, k) is None}
    if missing:
        cfg = cfg.copy()
        for key, value in missing.items():
            OmegaConf.update(cfg, key, value, force_add=True)
    return cfg


# sacrl 0.1's factories (``make_<algo>``, ``algos/base.py``'s ``legacy_factory``): with
# ``impl: fused`` each builds today's class, so its runs are today's algorithm.
LEGACY_FUSED = {
    "sacrl.algos.sac.make_sac": "sacrl.algos.sac.SAC",
    "sacrl.algos.td3.make_td3": "sacrl.algos.td3.TD3",
    "sacrl.algos.sac_v.make_sac_v": "sacrl.algos.sac_v.SACV",
}


def as_today(cfg: DictConfig) -> DictConfig:
    """``current_layout``, with an algo node of sacrl 0.1's fused implementation written as
    today's (``_target_`` the class it builds, no ``impl``): so a report puts an old run and
    a new one of the same experiment in one group. A resume keeps the node as saved."""
    cfg = current_layout(cfg)
    algo = cfg.get("algo")
    if algo is None or algo.get("impl") != "fused" or algo.get("_target_") not in LEGACY_FUSED:
        return cfg
    node = OmegaConf.to_container(algo, resolve=False)
    node["_target_"] = LEGACY_FUSED[node["_target_"]]
    del node["impl"]
    cfg = cfg.copy()
    cfg.algo = OmegaConf.create(node)
    return cfg


def load_saved(path: Path) -> DictConfig:
    """A run folder's config file, in today's layout."""
    return current_layout(OmegaConf.load(path))


def occupied(run_dir: Path) -> bool:
    """Whether ``run_dir`` already holds a run (a Hydra job folder with only .hydra/ does not)."""
    return any((run_dir / name).exists() for name in ("config.yaml", "metrics.csv", "ckpt"))


def refuse_occupied(run_dir: Path) -> None:
    """A new run aimed at a folder that holds one stops: only ``resume=`` continues a run."""
    if occupied(run_dir):
        raise ConfigError(
            f"{run_dir} already holds a run: continue it with resume={run_dir}, "
            "or give the new run its own folder (hydra.run.dir=...)"
        )


def _flat(cfg) -> dict[str, Any]:
    container = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else cfg
    out: dict[str, Any] = {}
    for key, value in container.items():
        if isinstance(value, dict) and value and key != "logger":
            out.update({f"{key}.{k}": v for k, v in _flat(value).items()})
        else:
            out[key] = value
    return out


def saved_config(run_dir: Path) -> Path:
    """A run's config.yaml; for a run killed before it wrote one, Hydra's copy of the
    composed config (``.hydra/config.yaml``, written before any of sacrl's work)."""
    for path in (run_dir / "config.yaml", run_dir / ".hydra" / "config.yaml"):
        if path.exists():
            return path
    raise ConfigError(f"resume={run_dir} is invalid: no config.yaml there")


def resume_changes(run_dir: Path, cfg: DictConfig) -> dict[str, tuple[Any, Any]]:
    """The keys ``cfg`` changes against the folder's config.yaml, {key: (old, new)}; a change
    outside ``RESUMABLE`` stops the resume with one line naming the key."""
    saved = saved_config(run_dir)
    old, new = _flat(load_saved(saved)), _flat(cfg)
    changes = {k: (old.get(k), new.get(k)) for k in old.keys() | new.keys()}
    changes = {k: v for k, v in sorted(changes.items()) if v[0] != v[1]}
    for key, (was, now) in changes.items():
        if key not in RESUMABLE and key.split(".")[0] not in RESUMABLE + NOT_SETTINGS:
            raise ConfigError(
                f"{key}={now} is invalid on resume: this run was trained with {key}={was}, and a "
                f"resume may change only {', '.join(RESUMABLE)}; start a new run instead"
            )
    return changes


def record_resume(run_dir: Path, cfg: DictConfig, changes: dict, frames: int | None) -> None:
    """config.yaml says what the run now does; resumes.jsonl keeps what each resume changed."""
    changed = {k: list(v) for k, v in changes.items() if k != "resume"}
    entry = {"time": time.strftime("%Y-%m-%dT%H:%M:%S"), "frames": frames, "changed": changed}
    with open(run_dir / RESUMES, "a") as f:
        f.write(json.dumps(entry, default=str) + "\n")
    if changed:
        saved = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
        saved.resume = None  # the folder's config is the run's, not this command's
        tmp = run_dir / "config.yaml.tmp"
        OmegaConf.save(saved, tmp)
        os.replace(tmp, run_dir / "config.yaml")


def resumed_config(run_dir: Path, overrides: list[str]) -> DictConfig:
    """The saved config of ``run_dir`` with the command line's value overrides on top."""
    saved = saved_config(run_dir)
    # ``++key=value``: how the CLI passes a resume's value overrides through Hydra (app.py)
    extra = [o.removeprefix("++") for o in overrides if not o.startswith("resume=")]
    for item in extra:
        key = item.split("=", 1)[0]
        if key.startswith(("+", "~")) or key in ("algo", "env", "logger", "experiment"):
            raise ConfigError(f"{item!r}: a resumed run keeps its config groups")
    cfg = OmegaConf.merge(load_saved(saved), OmegaConf.from_dotlist(extra))
    cfg.resume = str(run_dir)
    return cfg
