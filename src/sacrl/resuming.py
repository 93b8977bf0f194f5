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

from sacrl import __version__
from sacrl.errors import ConfigError
from sacrl.version import check_resumable, commit

RESUMES = "resumes.jsonl"
# What a resume may change: the budget, the periods, loggers, progress, threads, whether the
# evaluation's helper process runs and how many processes ES's population is spread over
# (its generations do not depend on it: tests/test_es_loop.py). Anything else would make the
# folder's results a mix of two configs. A dotted name allows that key alone, a plain one
# its subtree.
RESUMABLE = ("total_frames", "offpolicy.log_every", "eval.every", "ckpt_every", "logger",
             "progress", "runtime.threads", "runtime.eval_helper", "algo.workers")  # fmt: skip
NOT_SETTINGS = ("resume", "init_from")  # the command's own keys, not the run's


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
    outside ``RESUMABLE`` stops the resume with one line naming the key, and so does a folder
    written by another minor version of sacrl."""
    if (run_dir / "config.yaml").exists():  # else sacrl never started there (Hydra's copy)
        check_resumable(run_dir)
    saved = saved_config(run_dir)
    old, new = _flat(OmegaConf.load(saved)), _flat(cfg)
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
    entry = {"time": time.strftime("%Y-%m-%dT%H:%M:%S"), "frames": frames, "changed": changed,
             "sacrl": __version__, **commit()}  # fmt: skip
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
    cfg = OmegaConf.merge(OmegaConf.load(saved), OmegaConf.from_dotlist(extra))
    cfg.resume = str(run_dir)
    return cfg
