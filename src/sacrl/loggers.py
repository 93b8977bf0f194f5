"""Loggers beside ``metrics.csv``: TensorBoard events and an offline wandb run.

``metrics.csv`` is always written (reports and resume read it); the ``logger`` config group
adds these beside it. ``logger=none``, the default, adds nothing.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from sacrl.errors import MissingDependency


class TensorboardLogger:
    def __init__(self, run_dir: Path, **_: Any):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError as err:
            raise MissingDependency(
                "logger=tensorboard needs the tensorboard package: pip install tensorboard "
                "(in a sacrl checkout: pip install -e '.[tensorboard]')"
            ) from err
        self.writer = SummaryWriter(log_dir=str(run_dir / "tb"))

    def log(self, row: Mapping[str, float], step: int) -> None:
        for key, value in row.items():
            if value is not None and key != "frames":
                self.writer.add_scalar(key, value, global_step=step)
        self.writer.flush()

    def close(self) -> None:
        self.writer.close()


class WandbLogger:
    """An offline wandb run in ``<run_dir>/wandb``; upload later with ``wandb sync``.

    Each row is its own wandb step (a counter of this run's rows), with ``frames`` a metric
    that every chart uses as its x-axis: two rows at one frame count (the evaluations right
    before and right after an env switch) are both kept (wandb merges logs at one step).
    ``<run_dir>/wandb/run.json`` keeps the run's id, group, name and next step, so a
    resumed run continues the same wandb run (``resume="allow"``; ``wandb sync`` uploads its
    offline folders in order) with steps that go on from the first process's.
    """

    def __init__(
        self,
        run_dir: Path,
        config: dict,
        project: str = "sacrl",
        group: str | None = None,
        name: str | None = None,
        mode: str = "offline",
        run_id: str | None = None,
        **_: Any,
    ):
        try:
            import wandb
        except ImportError as err:
            raise MissingDependency(
                "logger=wandb needs the wandb package: pip install wandb "
                "(in a sacrl checkout: pip install -e '.[wandb]')"
            ) from err
        self.state_file = Path(run_dir) / "wandb" / "run.json"
        self.state = self._identity(config, run_id, group, name)
        self.run = wandb.init(
            project=project,
            group=self.state["group"],
            name=self.state["name"],
            config=config,
            dir=str(run_dir),
            mode=mode,
            id=self.state["id"],
            resume="allow",
            settings=wandb.Settings(silent=True, console="off"),
        )
        self.state["id"] = self.run.id
        self._save()
        self.run.define_metric("frames")
        self.run.define_metric("*", step_metric="frames")

    def _identity(self, config: dict, run_id, group, name) -> dict:
        """Given values, else the run folder's saved ones, else the defaults (the id: None,
        wandb makes one)."""
        saved = json.loads(self.state_file.read_text()) if self.state_file.exists() else {}
        default_group, default_name = run_identity(self.state_file.parents[1], config)
        return {
            "id": run_id or saved.get("id"),
            "group": group or saved.get("group") or default_group,
            "name": name or saved.get("name") or default_name,
            "next_step": int(saved.get("next_step", 0)),
        }

    def _save(self) -> None:
        self.state_file.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.state_file.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.state))
        os.replace(tmp, self.state_file)

    def log(self, row: Mapping[str, float], step: int) -> None:
        """``step`` (the frame count) is the row's ``frames``; the wandb step is the row's
        index, so rows that share a frame count stay apart."""
        values = {k: v for k, v in row.items() if v is not None}
        self.run.log(values, step=self.state["next_step"])
        self.state["next_step"] += 1
        self._save()

    def log_video(self, path: Path, step: int) -> None:
        """At the step of the row that follows (its evaluation), so it joins that row."""
        import wandb

        video = wandb.Video(str(path), format="mp4")
        self.run.log({"eval/video": video}, step=self.state["next_step"])

    def close(self) -> None:
        self.run.finish()


def run_identity(run_dir: Path, config: dict) -> tuple[str, str]:
    """(group, name) of a run, as ``sacrl.report`` groups runs: the group is the config
    without the seed (a digest of it, after a label of algo, env and the command line's
    overrides), the name the same label with the seed."""
    from sacrl.reporting.runs import Run

    run = Run(run_dir, config, _overrides(run_dir), choices={}, status=None)
    settings = {k: v for k, v in run.settings().items() if k.rsplit(".", 1)[-1] != "seed"}
    digest = hashlib.sha1(repr(sorted(settings.items())).encode()).hexdigest()[:8]
    extra = [o for o in run.label_overrides() if not o.startswith("runtime.seeds_per_process=")]
    label = " ".join([f"{run.algo} on {run.env}", *extra])
    return _fit(label, f" #{digest}"), _fit(label, f" seed={config.get('seed')}")


def _overrides(run_dir: Path) -> list[str] | None:
    """The command line of the run's Hydra job; a seed of ``runtime.seeds_per_process`` reads its
    job's (the folder above)."""
    grouped = (run_dir.parent / "seed_group.json").exists()
    for folder in (run_dir, run_dir.parent) if grouped else (run_dir,):
        path = folder / ".hydra" / "overrides.yaml"
        if path.exists():
            return [str(o) for o in OmegaConf.load(path)]
    return None


def _fit(label: str, suffix: str, limit: int = 128) -> str:
    """``label + suffix`` within wandb's 128 characters for groups and names."""
    room = limit - len(suffix)
    return (label if len(label) <= room else label[: room - 3] + "...") + suffix


# Run folders of sacrl 0.1 saved their logger nodes without ``_target_``.
_BEFORE_TARGETS = {
    "tensorboard": "sacrl.loggers.TensorboardLogger",
    "wandb": "sacrl.loggers.WandbLogger",
}


def make_loggers(logger_cfg: Mapping[str, Any] | None, run_dir: Path, config: dict) -> list:
    """One logger per node of the ``logger`` group that names a constructor (``_target_``);
    ``none`` names none (nor does ``csv``, in older run folders): metrics.csv is written
    anyway."""
    from hydra.utils import get_object  # not instantiate: it would wrap MissingDependency

    loggers = []
    for name, node in (logger_cfg or {}).items():
        options = dict(node or {})
        target = options.pop("_target_", _BEFORE_TARGETS.get(name))
        if target is not None:
            loggers.append(get_object(target)(run_dir=run_dir, config=config, **options))
    return loggers
