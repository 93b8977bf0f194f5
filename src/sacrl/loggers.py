"""Loggers beside ``metrics.csv``: TensorBoard events and an offline wandb run.

``metrics.csv`` is always written (reports and resume read it); the ``logger`` config group
adds these. ``logger=csv`` (the default) and ``logger=none`` add nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from sacrl.errors import MissingDependency


class TensorboardLogger:
    def __init__(self, run_dir: Path, **_: Any):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError as err:
            raise MissingDependency(
                "logger=tensorboard needs the tensorboard package: pip install 'sacrl[tensorboard]'"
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
    """An offline wandb run in ``<run_dir>/wandb``; upload later with ``wandb sync``."""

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
                "logger=wandb needs the wandb package: pip install 'sacrl[wandb]'"
            ) from err
        self.run = wandb.init(
            project=project,
            group=group,
            name=name,
            config=config,
            dir=str(run_dir),
            mode=mode,
            id=run_id,
            resume="allow" if run_id else None,
            settings=wandb.Settings(silent=True, console="off"),
        )

    def log(self, row: Mapping[str, float], step: int) -> None:
        self.run.log({k: v for k, v in row.items() if v is not None}, step=step)

    def log_video(self, path: Path, step: int) -> None:
        import wandb

        self.run.log({"eval/video": wandb.Video(str(path), format="mp4")}, step=step)

    def close(self) -> None:
        self.run.finish()


_LOGGERS = {"tensorboard": TensorboardLogger, "wandb": WandbLogger}


def make_loggers(logger_cfg: Mapping[str, Any] | None, run_dir: Path, config: dict) -> list:
    """One logger per entry of the ``logger`` group (``csv``/``none`` add nothing)."""
    loggers = []
    for name, options in (logger_cfg or {}).items():
        if name in ("csv", "none"):
            continue
        if name not in _LOGGERS:
            raise MissingDependency(
                f"logger={name} is unknown; choose from csv, tensorboard, wandb"
            )
        loggers.append(_LOGGERS[name](run_dir, config=config, **dict(options or {})))
    return loggers
