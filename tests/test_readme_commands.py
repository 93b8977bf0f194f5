"""Every `python -m sacrl ...` command the README shows passes the config check (and the two
it shows failing fail with the line it prints), so a reader's first copy-paste works."""

from __future__ import annotations

import itertools
import re
import shlex
from pathlib import Path

import pytest

from sacrl.errors import ConfigError
from sacrl.schema import validate
from tests.conftest import make_cfg

README = Path(__file__).resolve().parents[1] / "README.md"
NOT_CHECKED = ("resume=", "init_from=", "--cfg")  # need a run folder, or print the config


def commands() -> list[tuple[str, list[str]]]:
    found = []
    for line in README.read_text().splitlines():
        match = re.match(r"(\$ )?python -m sacrl (.*)", line)
        if not match or any(word in line for word in NOT_CHECKED):
            continue
        words = [
            w for w in shlex.split(match.group(2).split("  #")[0]) if not w.startswith("hydra")
        ]
        found.append((line, words))
    return found


def jobs(words: list[str]) -> list[list[str]]:
    """A multirun's jobs (each comma list is a sweep), else the one job."""
    if "-m" not in words:
        return [words]
    words = [w for w in words if w != "-m"]
    choices = []
    for w in words:
        key, _, value = w.partition("=")
        swept = "," in value and not value.startswith("[")
        choices.append([f"{key}={v}" for v in value.split(",")] if swept else [w])
    return [list(job) for job in itertools.product(*choices)]


CASES = commands()


def test_the_readme_shows_commands():
    assert len(CASES) > 20


def trunk_of(folder: str) -> list[str]:
    """The words of the README command that makes the run folder ``folder``."""
    for line, words in CASES:
        if f"hydra.run.dir={folder}" in line and not any(w.startswith("branch=") for w in words):
            return words
    raise AssertionError(f"the README branches from {folder}, which no command of it makes")


def check_branch(words: list[str], tmp_path: Path) -> None:
    """A branch command: its overrides on the config of the README's trunk command."""
    from omegaconf import OmegaConf

    from sacrl.resuming import branched_config

    spec = next(w for w in words if w.startswith("branch=")).split("=", 1)[1]
    folder, at, frames = spec.partition("@")
    parent = tmp_path / folder
    parent.mkdir(parents=True)
    OmegaConf.save(make_cfg(*trunk_of(folder), tiny=False), parent / "config.yaml")
    others = [w for w in words if not w.startswith("branch=")]
    validate(branched_config(f"{parent}{at}{frames}", others))


@pytest.mark.parametrize("line,words", CASES, ids=[c[0][:60] for c in CASES])
def test_a_readme_command_passes_the_check(line, words, tmp_path):
    if any(w.startswith("branch=") for w in words):
        check_branch(words, tmp_path)
        return
    if line.startswith("$ "):  # an example of a refusal, shown with its output
        with pytest.raises(ConfigError):
            validate(make_cfg(*words, tiny=False))
        return
    for job in jobs(words):
        validate(make_cfg(*job, tiny=False))
