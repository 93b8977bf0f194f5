"""Run folders as a report sees them: config, overrides, status and metrics rows.

A run folder is any folder holding ``config.yaml`` (sacrl writes it when a run starts) or
Hydra's ``.hydra/config.yaml`` (a job that failed before sacrl could write its own).
Runs are grouped by their whole resolved config except the seed and the settings that do
not change what is learned (progress bar, thread count, loggers, the resume path, where
the evaluation runs).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from sacrl import status as run_status
from sacrl.metrics import read_metrics

# Keys that differ between the seeds of one experiment, or never change results (a name
# leaves out its subtree).
NOT_GROUPED = ("seed", "resume", "progress", "logger", "runtime.threads", "runtime.eval_helper",
               "runtime.seeds_per_process")  # fmt: skip
RETURN = "eval/return_mean"
TRAIN_RETURN = "train/episode_return"  # mean of the training episodes since the last row
EVAL_STATS = {"return_mean", "return_std", "return_min", "return_max", "length_mean"}


def _number(text: str) -> float | None:
    if text is None or text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return None if math.isnan(value) else value


def flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(tree, dict):
        out = {}
        for key, value in tree.items():
            out.update(flatten(value, f"{prefix}{key}."))
        return out
    if isinstance(tree, list):
        return {prefix[:-1]: tuple(tree)}
    return {prefix[:-1]: tree}


@dataclass
class Run:
    path: Path
    config: dict
    overrides: list[str] | None
    choices: dict
    status: dict | None
    rows: list[dict[str, float | None]] = field(default_factory=list)
    superseded_by: Path | None = None  # --latest: a later run of this config and seed

    @property
    def started(self) -> float:
        """When the run started: its config.yaml's modification time (written once, at the
        start; a resume leaves it alone)."""
        try:
            return (self.path / "config.yaml").stat().st_mtime
        except OSError:
            return 0.0

    @property
    def algo(self) -> str:
        if self.choices.get("algo"):
            return str(self.choices["algo"])
        # sacrl.algos.<module>.<class>: the module is the algo's name (sac, sac_v, td3, es);
        # the TorchRL adapter's runs are named by their loss too (torchrl_loss:REDQLoss)
        algo = self.config.get("algo") or {}
        parts = str(algo.get("_target_", "?")).split(".")
        if len(parts) > 3 and parts[:2] == ["sacrl", "algos"]:
            loss = str((algo.get("loss") or {}).get("_target_", "")).rsplit(".", 1)[-1]
            return f"{parts[2]}:{loss}" if loss else parts[2]
        return parts[-1].removeprefix("make_")

    @property
    def env(self) -> str:
        return str((self.config.get("env") or {}).get("name") or self.choices.get("env", "?"))

    @property
    def seed(self) -> Any:
        return self.config.get("seed")

    @property
    def frames(self) -> int:
        return int(self.rows[-1]["frames"] or 0) if self.rows else 0

    @property
    def total_frames(self) -> int:
        return int(self.config.get("total_frames") or 0)

    @property
    def evals(self) -> list[dict[str, float | None]]:
        """Evaluation rows; for a frame evaluated twice (right before and right after an
        env switch), both rows, in the order they were written."""
        return [r for r in self.rows if r.get(RETURN) is not None]

    def problem(self) -> str | None:
        """Why this run is left out of the statistics, or None when it finished."""
        verdict = self.verdict()
        return None if verdict is None else verdict[1]

    def verdict(self) -> tuple[str, str] | None:
        """(category, why) for a run left out, None for a finished one. A run marked done
        is finished even when its last row falls short of total_frames (nothing logged
        exactly at the budget); only a run not marked done can be unfinished. A diverged
        run's frame and error come from its status.json when it holds them."""
        status = self.status or {}
        state = status.get("status")
        at = f"frame {self.frames} of {self.total_frames}"
        if self.superseded_by is not None:
            return "superseded", (f"seed {self.seed} ran again later, in {self.superseded_by} "
                                  "(--latest counts the latest run of each seed)")  # fmt: skip
        if state == "failed":
            return "failed", f"failed: {status.get('error', 'unknown error')}"
        if state == "interrupted":
            return "interrupted", f"interrupted at {at}"
        if state == "diverged":
            at = f"frame {status.get('frames', self.frames)} of {self.total_frames}"
            detail = status.get("error") or status.get("reason")
            return "diverged", f"diverged at {at}" + (f": {detail}" if detail else "")
        if state == "done" and len(self.rows) < int(status.get("rows", 0)):
            return "unfinished", (
                f"metrics.csv was cut short: it ends at frame {self.frames} with "
                f"{len(self.rows)} rows, but the run finished {status.get('frames')} frames "
                f"with {status['rows']}"
            )
        if not self.rows:
            return (
                "not started",
                "no metrics (did not start)" if state else "no metrics and no status",
            )
        if state != "done" and self.frames < self.total_frames:
            how = "still running or killed" if state == "running" else "stopped"
            return "unfinished", f"did not finish ({how}): {at}"
        if not self.evals:
            return "no evaluation", "finished without any evaluation (eval.every=0?)"
        return None

    def settings(self) -> dict[str, str]:
        """The flattened config that makes the experiment (NOT_GROUPED keys left out)."""
        flat = {k: repr(v) for k, v in flatten(self.config).items() if not _left_out(k)}
        if flat.get("init_from", "None") != "None":  # each seed starts from its own run
            flat["init_from"] = "set"
        return flat

    def group_key(self, ignored: frozenset = frozenset()) -> tuple:
        return tuple(sorted((k, v) for k, v in self.settings().items() if k not in ignored))

    def label_overrides(self) -> list[str]:
        """The command line's overrides that say what this experiment is: not the config
        group choices algo/env (named anyway), not the seed or other NOT_GROUPED keys."""
        out = []
        for o in self.overrides or []:
            key = o.split("=", 1)[0].lstrip("+~")
            if key in ("algo", "env") or _left_out(key) or key.startswith("hydra"):
                continue
            out.append(o)
        return out

    def extra_eval_keys(self) -> list[str]:
        """``eval/<key>`` columns beyond the return statistics (success, stair step...)."""
        keys = []
        for row in self.evals:
            for k, v in row.items():
                if k.startswith("eval/") and k[5:] not in EVAL_STATS and v is not None:
                    if k not in keys:
                        keys.append(k)
        return keys


def _load_yaml(path: Path) -> Any:
    return OmegaConf.to_container(OmegaConf.load(path), resolve=False)


def _left_out(key: str) -> bool:
    """Whether a flattened config key is one of ``NOT_GROUPED`` or inside one."""
    return any(key == name or key.startswith(name + ".") for name in NOT_GROUPED)


def _load_config(path: Path) -> dict:
    return _load_yaml(path)


def load_run(path: Path) -> Run:
    hydra_dir = path / ".hydra"
    config_file = path / "config.yaml"
    if not config_file.exists():
        config_file = hydra_dir / "config.yaml"
    try:
        config = _load_config(config_file)
    except Exception:  # a config Hydra could not resolve, a torn write
        config = {}
    overrides = None
    if (hydra_dir / "overrides.yaml").exists():
        overrides = [str(o) for o in _load_yaml(hydra_dir / "overrides.yaml")]
    choices = {}
    if (hydra_dir / "hydra.yaml").exists():
        try:
            hydra_cfg = OmegaConf.load(hydra_dir / "hydra.yaml")
            choices = dict(OmegaConf.to_container(hydra_cfg.hydra.runtime.choices))
        except Exception:
            choices = {}
    rows = []
    if (path / "metrics.csv").exists():
        rows = [{k: _number(v) for k, v in r.items()} for r in read_metrics(path / "metrics.csv")]
    return Run(path, config, overrides, choices, run_status.read(path), rows)


def is_run_dir(path: Path) -> bool:
    """A run's folder; a seed group's folder (``runtime.seeds_per_process``) is not one: its
    seeds' run folders are inside it."""
    if (path / "seed_group.json").exists():
        return False
    return (path / "config.yaml").exists() or (path / ".hydra" / "config.yaml").exists()


def find_runs(folders: list[str | Path]) -> list[Run]:
    """Every run folder at or below ``folders`` (a run folder's own subfolders are not
    searched), in path order."""
    found: dict[Path, Path] = {}  # by the resolved path: one folder given twice, or nested
    for folder in folders:
        folder = Path(folder)
        if not folder.exists():
            raise FileNotFoundError(f"{folder}: no such folder")
        stack = [folder]
        while stack:
            here = stack.pop()
            if is_run_dir(here):
                found.setdefault(here.resolve(), here)
                continue
            stack.extend(p for p in here.iterdir() if p.is_dir() and not p.name.startswith("."))
    return [load_run(p) for p in sorted(found.values())]


@dataclass
class Group:
    label: str
    runs: list[Run]  # finished runs, the ones the statistics use

    @property
    def seeds(self) -> list:
        return [r.seed for r in self.runs]


class DuplicateSeedError(ValueError):
    """One seed of one config in two run folders: counting both would overstate n and
    narrow the interval (two copies of a grid combined, a seed rerun beside its first run)."""


def check_seeds(groups: list[Group]) -> None:
    """Raise DuplicateSeedError when a group holds one seed twice (seeds None not checked)."""
    for group in groups:
        first: dict = {}
        for run in group.runs:
            if run.seed is not None and run.seed in first:
                raise DuplicateSeedError(
                    f"group '{group.label}' has seed {run.seed} twice: "
                    f"{first[run.seed].path} and {run.path} (--latest counts the latest "
                    "run of each seed)"
                )
            first.setdefault(run.seed, run)


def supersede(groups: list[Group]) -> list[Run]:
    """``--latest``: in each group, a seed that ran more than once counts its latest run
    (the last started); the earlier ones are marked superseded, dropped from the group and
    returned."""
    dropped = []
    for group in groups:
        latest: dict = {}
        for run in sorted(group.runs, key=lambda r: r.started):
            if run.seed is not None and run.seed in latest:
                dropped.append(latest[run.seed])
            latest[run.seed] = run
        for run in dropped:
            if run in group.runs:
                run.superseded_by = latest[run.seed].path
                group.runs.remove(run)
    return dropped


def group_runs(runs: list[Run]) -> tuple[list[Group], list[str]]:
    """Finished runs grouped by config, and the settings every group shares. A label names
    algo and env and what else sets the group apart from the others."""
    ignored = schema_changes(runs)
    by_key: dict[tuple, list[Run]] = defaultdict(list)
    for run in runs:
        by_key[run.group_key(ignored)].append(run)
    extras = {key: _extra(key, members[0], by_key) for key, members in by_key.items()}
    shared = [o for o in next(iter(extras.values()), []) if all(o in e for e in extras.values())]
    groups = []
    for key, members in by_key.items():
        own = [o for o in extras[key] if o not in shared]
        head = f"{members[0].algo} on {members[0].env}"
        groups.append(Group(head + (f" ({' '.join(own)})" if own else ""), members))
    return groups, shared


def schema_changes(runs: list[Run]) -> frozenset:
    """Keys that only some runs have, with one value wherever they appear: settings added to
    sacrl between the runs (older runs lack them), which do not tell experiments apart."""
    values: dict[str, set] = defaultdict(set)
    count: dict[str, int] = defaultdict(int)
    for run in runs:
        for k, v in run.settings().items():
            values[k].add(v)
            count[k] += 1
    return frozenset(k for k in values if count[k] < len(runs) and len(values[k]) == 1)


def _extra(key: tuple, first: Run, by_key: dict[tuple, list[Run]]) -> list[str]:
    if first.overrides is not None:
        return first.label_overrides()
    # runs made without Hydra: the config values another group of the same algo/env lacks
    mine = dict(key)
    extra = []
    for other, members in by_key.items():
        if members[0].algo != first.algo or members[0].env != first.env:
            continue
        for k, v in dict(other).items():
            if mine.get(k) != v and f"{k}={mine.get(k)}" not in extra:
                extra.append(f"{k}={mine.get(k)}")
    return extra
