"""Which sacrl wrote a run folder: ``version.json`` holds the version and, run from a git
checkout, the commit (and whether the tree had uncommitted changes). A resume under another
minor version is refused: its checkpoints, keys and numbers may not be this version's."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from sacrl import __version__
from sacrl.errors import ConfigError

STAMP = "version.json"
_PACKAGE = Path(__file__).resolve().parent


def commit() -> dict:
    """The git commit of the checkout sacrl runs from (``{}`` for an installed package)."""

    def git(*args: str) -> str:
        out = subprocess.run(["git", *args], cwd=_PACKAGE, capture_output=True, text=True,
                             timeout=10, check=True)  # fmt: skip
        return out.stdout.strip()

    try:
        top = Path(git("rev-parse", "--show-toplevel"))
        if (top / "src" / "sacrl").resolve() != _PACKAGE:  # a venv inside someone's repo
            return {}
        return {"commit": git("rev-parse", "HEAD"), "dirty": bool(git("status", "--porcelain"))}
    except (OSError, subprocess.SubprocessError):
        return {}


def stamp(run_dir: Path) -> None:
    """Write ``version.json`` into a new run folder (a resumed one keeps its own)."""
    path = Path(run_dir) / STAMP
    if not path.exists():
        path.write_text(json.dumps({"sacrl": __version__, **commit()}) + "\n")


def minor(version: str) -> tuple[str, ...]:
    return tuple(version.split(".")[:2])


def check_resumable(run_dir: Path) -> None:
    """Refuse, in one line, to resume a folder written by another minor version of sacrl."""
    path = Path(run_dir) / STAMP
    try:
        written = json.loads(path.read_text()).get("sacrl")
    except FileNotFoundError:
        written = None
    except (OSError, ValueError, AttributeError):
        written = "unreadable"
    if written is None:
        raise ConfigError(
            f"resume={run_dir} is invalid: it has no {STAMP}, so it was written before sacrl "
            f"0.3 (this is sacrl {__version__}); resume it with the sacrl that wrote it"
        )
    if not isinstance(written, str) or minor(written) != minor(__version__):
        raise ConfigError(
            f"resume={run_dir} is invalid: it was written by sacrl {written}, this is sacrl "
            f"{__version__}; resume it with sacrl {written}, or start a new run"
        )
