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
from sacrl import status as run_status
from sacrl.errors import ConfigError
from sacrl.schema.moved import RETIRED
from sacrl.version import check_resumable, commit

RESUMES = "resumes.jsonl"
# The packages a run folder's config may name as ``_target_``: a folder shared by someone
# else must not make sacrl import and call their code. A user's own algorithm, logger or
# loss package is added with SACRL_TRUSTED_TARGETS=pkg[,pkg...].
TRUSTED = ("sacrl", "torchrl", "torch.nn")
# What a resume may change: the budget, the periods (and which checkpoints are kept),
# loggers, progress, threads, whether the evaluation's helper process runs and how many
# processes ES's population is spread over (its generations do not depend on it:
# tests/test_es_loop.py). Anything else would make the folder's results a mix of two
# configs. A name allows that key and its subtree.
RESUMABLE = ("total_frames", "offpolicy.log_every", "eval.every", "ckpt_every", "ckpt_keep_every",
             "logger", "progress", "runtime.threads", "runtime.eval_helper",
             "algo.workers", "objective")  # fmt: skip
NOT_SETTINGS = ("resume", "init_from", "branch")  # the command's own keys, not the run's
# What a branch (``branch=<run>``: a new run from another run's whole state) may change
# beside what a resume may: the env's leg schedule (report 001's "change the world and go
# on"), which starts new episodes at the branch point.
BRANCHABLE = (*RESUMABLE, "env.name", "env.kwargs.disabled_legs", "env.disable_at",
              "env.info_keys")  # fmt: skip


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
        if isinstance(value, dict) and key != "logger":  # an empty one holds no setting
            out.update({f"{key}.{k}": v for k, v in _flat(value).items()})
        else:
            out[key] = value
    return out


def trusted_packages() -> tuple[str, ...]:
    extra = os.environ.get("SACRL_TRUSTED_TARGETS", "")
    return TRUSTED + tuple(p.strip() for p in extra.split(",") if p.strip())


def untrusted_target(node: Any, where: str = "") -> str | None:
    """The first ``key=_target_`` of ``node`` (a plain container) outside the trusted
    packages, as ``key=value``; None when every one is inside."""
    if isinstance(node, dict):
        target = node.get("_target_")
        if target is not None:
            if not any(str(target) == p or str(target).startswith(p + ".")
                       for p in trusted_packages()):  # fmt: skip
                return f"{where}_target_={target}"
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return None
    for key, value in items:
        found = untrusted_target(value, f"{where}{key}.")
        if found is not None:
            return found
    return None


def without_retired(cfg):
    """A run folder's config (a DictConfig or, from a checkpoint, a plain dict) without the
    removed keys that hold the value every run now has (``schema.moved.RETIRED``): a run
    with ``algo.precision: fp32`` is a run of this sacrl. Any other value stays, for the
    schema to refuse in one line."""
    for dotted, value in RETIRED.items():
        node, _, leaf = dotted.rpartition(".")
        parent = cfg.get(node) if node else cfg
        if isinstance(parent, dict | DictConfig) and parent.get(leaf) == value:
            parent.pop(leaf)
    return cfg


def read_config(path: Path) -> DictConfig:
    """A run folder's config file, refused in one line naming the file when it is not YAML,
    not a mapping, or names a ``_target_`` outside the trusted packages (``TRUSTED``); read
    without its retired keys (``without_retired``)."""
    try:
        cfg = OmegaConf.load(path)
    except OSError as err:
        raise ConfigError(f"{path} cannot be read: {err.strerror}") from None
    except Exception as err:  # yaml's and OmegaConf's errors: a file edited by hand
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError(f"{path} is not a valid config: {first[:160]}") from None
    if not isinstance(cfg, DictConfig) or not cfg:
        what = "empty" if cfg is None or not cfg else "a list, not a mapping of keys"
        raise ConfigError(f"{path} is not a valid config: it is {what}")
    found = untrusted_target(OmegaConf.to_container(cfg, resolve=False))
    if found is not None:
        raise ConfigError(
            f"{path} is not allowed: {found} is outside {', '.join(TRUSTED)}, and a run "
            "folder's config may not run other code; if it is your own package, allow it "
            "with SACRL_TRUSTED_TARGETS=<package>"
        )
    return without_retired(cfg)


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
    refuse_lost_config(run_dir)
    changes = config_changes(read_config(saved_config(run_dir)), cfg)
    changed = forbidden_change(changes)
    if changed is not None:
        key, was, now = changed
        raise ConfigError(
            f"{key}={now} is invalid on resume: this run was trained with {key}={was}, and a "
            f"resume may change only {', '.join(RESUMABLE)}; start a new run instead"
        )
    return changes


def config_changes(old_cfg, new_cfg) -> dict[str, tuple[Any, Any]]:
    """{key: (old, new)} for each flattened key whose value differs."""
    old, new = _flat(old_cfg), _flat(new_cfg)
    changes = {k: (old.get(k), new.get(k)) for k in old.keys() | new.keys()}
    return {k: v for k, v in sorted(changes.items()) if v[0] != v[1]}


def forbidden_change(changes: dict[str, tuple[Any, Any]], allowed=RESUMABLE) -> tuple | None:
    """The first (key, old, new) of ``config_changes`` outside ``allowed`` (a name allows
    its subtree)."""
    for key, (was, now) in changes.items():
        if not any(key == name or key.startswith(name + ".")
                   for name in (*allowed, *NOT_SETTINGS)):  # fmt: skip
            return key, was, now
    return None


def parse_branch(spec: str) -> tuple[Path, int | str | None]:
    """``<run folder>``, ``<run folder>@<frames>`` or ``<run folder>@switch``: the parent and
    which of its checkpoints (the latest, one kept at that frame, the one kept right before
    its env switch)."""
    folder, sep, at = str(spec).rpartition("@") if "@" in str(spec) else (spec, "", "")
    if sep and not (at.isdigit() or at == SWITCH):
        raise ConfigError(f"branch={spec} is invalid: after @ comes a frame count or 'switch'")
    parent = Path(folder)
    if not (parent / "config.yaml").exists():
        raise ConfigError(f"branch={spec} is invalid: {parent} holds no sacrl run (no config.yaml)")
    return parent, (int(at) if at.isdigit() else at) if sep else None


def branched_config(spec: str, overrides: list[str]) -> DictConfig:
    """A branch's config: its parent's config.yaml with the command line's value overrides,
    refused in one line where they change a key outside ``BRANCHABLE``."""
    parent, _ = parse_branch(spec)
    extra = [o.removeprefix("+") if "." in o.split("=", 1)[0] else o  # +env.kwargs.x=... too
             for o in overrides if not o.startswith("branch=")]  # fmt: skip
    cfg = resumed_config(parent, extra)
    cfg.resume, cfg.branch, cfg.init_from = None, str(spec), None
    changed = forbidden_change(config_changes(read_config(parent / "config.yaml"), cfg),
                               BRANCHABLE)  # fmt: skip
    if changed is not None:
        key, was, now = changed
        raise ConfigError(
            f"{key}={now} is invalid on a branch: its parent was trained with {key}={was}, and "
            f"a branch may change only {', '.join(BRANCHABLE)}; start a new run instead"
        )
    return cfg


SWITCH = "switch"  # branch=<run>@switch: the checkpoint kept right before the env switch
AUTO = "auto"  # resume=auto: continue this command's folder if it holds its run


def auto_resume(run_dir: Path, cfg: DictConfig) -> str:
    """What ``resume=auto`` does with ``run_dir``: ``new`` where it holds no run, ``resume``
    where it holds this command's run (the keys a resume may change aside), ``done`` where
    that run has reached ``cfg.total_frames``. A folder holding another config is refused in
    one line naming the first key that differs. Files only: no torch."""
    if not occupied(run_dir):
        return "new"
    refuse_lost_config(run_dir)
    check_resumable(run_dir)
    changed = forbidden_change(config_changes(read_config(run_dir / "config.yaml"), cfg))
    if changed is not None:
        key, was, now = changed
        raise ConfigError(
            f"resume=auto: {run_dir} holds a run with {key}={was}, this command has "
            f"{key}={now}; give this run its own folder (hydra.run.dir=...)"
        )
    status = run_status.read(run_dir) or {}
    done = status.get("status") == "done" and int(status.get("frames") or 0) >= int(
        cfg.total_frames
    )
    return "done" if done else "resume"


def refuse_lost_config(run_dir: Path) -> None:
    """A folder that trained (checkpoints or metrics) has its config.yaml: Hydra's copy in
    .hydra/ is the config the run started with, older than any extending resume."""
    if (run_dir / "config.yaml").exists():
        return
    trained = [n for n in ("ckpt/last.pt", "ckpt/prev.pt", "metrics.csv") if (run_dir / n).exists()]
    if trained:
        raise ConfigError(
            f"resume={run_dir} is invalid: its config.yaml is missing, though it holds "
            f"{trained[0]}; restore config.yaml (.hydra/config.yaml is only the config the run "
            "started with), or start a new run"
        )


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
    cfg = OmegaConf.merge(read_config(saved), OmegaConf.from_dotlist(extra))
    cfg.resume = str(run_dir)
    return cfg
