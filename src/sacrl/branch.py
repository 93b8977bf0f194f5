"""``branch=<run>[@frames]``: a new run that starts from another run's whole state (networks,
optimisers, replay buffer, counters, RNG, the env mid-episode) at one of its checkpoints,
in a folder of its own, with the keys ``resuming.BRANCHABLE`` names changed (report 001:
train on four legs, then go on with three, and a four-leg control from the same point).

The branch's folder starts with the parent's ``metrics.csv`` rows up to the branch point
(so its curve is whole on the frames axis and a report shows trunk and branches on one
axis) and ``branch.json``: the parent, the checkpoint, its frame and what changed. A
branch whose env settings changed starts new episodes at the branch point; one with
nothing changed goes on exactly as its parent would have.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from omegaconf import DictConfig

from sacrl import checkpoint as ckpt
from sacrl.errors import ConfigError
from sacrl.metrics import read_metrics
from sacrl.resuming import SWITCH, config_changes, parse_branch, read_config

RECORD = "branch.json"


def branch_checkpoint(parent: Path, frames: int | str | None) -> Path:
    """The parent's latest checkpoint, the one it kept at ``frames``, or (``switch``) the one
    it kept right before its env switch (``ckpt_keep_every``)."""
    if frames is None:
        return ckpt.find_checkpoint(parent)
    if frames == SWITCH:
        found = sorted((parent / "ckpt").glob(f"{ckpt.SWITCH_PREFIX}*.pt"))
        if not found:
            raise ConfigError(
                f"branch={parent}@switch is invalid: {parent} kept no checkpoint before an env "
                "switch (it needs ckpt_keep_every > 0 when the switch happens)"
            )
        return found[0]
    kept = {}
    for file in sorted((parent / "ckpt").glob("*.pt")):
        if file.name.startswith(ckpt.SWITCH_PREFIX):
            continue  # @switch names those
        try:
            kept[int(ckpt.load(file)["counters"]["frames"])] = file
        except (ConfigError, KeyError, TypeError):
            continue  # best.pt (its counters are flat), or a file that does not load
    if frames not in kept:
        have = ", ".join(str(f) for f in sorted(kept)) or "none"
        raise ConfigError(
            f"branch={parent}@{frames} is invalid: {parent} keeps no checkpoint at frame "
            f"{frames} (it has: {have})"
        )
    return kept[frames]


def branch_state(run_dir: Path, cfg: DictConfig) -> dict:
    """The parent's state for this branch, its metrics rows and ``branch.json`` written into
    ``run_dir`` (the branch's first start; its later resumes read its own checkpoints)."""
    parent, at = parse_branch(cfg.branch)
    file = branch_checkpoint(parent, at)
    state = ckpt.load(file)
    if "buffer" not in state and "algo" not in state:
        raise ConfigError(f"branch={cfg.branch} is invalid: {file} holds no run state")
    frames = int(state["counters"]["frames"])
    changed = {k: v for k, v in config_changes(read_config(parent / "config.yaml"), cfg).items()
               if k.split(".")[0] not in ("resume", "branch", "init_from")}  # fmt: skip
    if any(k.startswith("env.") for k in changed) and "env" in state:
        state["env"], state["switches"] = None, []  # another world from here: new episodes
    _copy_rows(parent / "metrics.csv", run_dir / "metrics.csv", frames)
    record = {"parent": str(parent.resolve()), "checkpoint": str(file.resolve()),
              "frames": frames, "changed": {k: list(v) for k, v in changed.items()}}  # fmt: skip
    (run_dir / RECORD).write_text(json.dumps(record, indent=1, default=str) + "\n")
    state.pop("folder", None)  # the parent's record: this folder's own comes with its saves
    return state


def _copy_rows(source: Path, target: Path, frames: int) -> None:
    if not source.exists():
        return
    with open(source, newline="") as f:
        header = next(csv.reader(f), None)
    rows = [r for r in read_metrics(source) if int(r["frames"]) <= frames]
    with open(target, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=header or [], restval="")
        writer.writeheader()
        writer.writerows(rows)
