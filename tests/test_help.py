"""``python -m sacrl --help``: sacrl's own page, built from the schema and conf/, fast."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from sacrl.app import config_dir
from sacrl.cli_help import help_page
from sacrl.schema.base import Count
from sacrl.schema.run import Eval, Run
from tests.helpers import ALGOS, config_choices

CONF = Path(config_dir())
# The page printed by the entry point, and whether torch was imported to print it.
PRINT_HELP = (
    "import sys; sys.argv = ['sacrl', *sys.argv[1:]]; from sacrl.__main__ import main; "
    "rc = main(); print('torch imported' if 'torch' in sys.modules else ''); sys.exit(rc)"
)


def _help(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", PRINT_HELP, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=60)  # fmt: skip


def _leaves(node, prefix: str = ""):
    for key, value in node.items():
        if isinstance(value, dict) and value:
            yield from _leaves(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}"


def test_help_names_every_group_choice_and_key_of_the_config(tmp_path):
    out = _help("--help", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    page = out.stdout
    assert page.startswith("usage: python -m sacrl") and "powered by Hydra" not in page
    assert "torch imported" not in page  # the page needs no torch: it prints within a second
    for group in [p.name for p in CONF.iterdir() if p.is_dir() and p.name != "hydra"]:
        assert any(line.startswith(f"  {group} ") for line in page.splitlines()), group
        assert all(choice in page for choice in config_choices(group)), group
    config = OmegaConf.to_container(OmegaConf.load(CONF / "config.yaml"))
    del config["defaults"], config["hydra"]
    for key in _leaves(config):  # every key of conf/config.yaml with its default
        assert f"  {key}=" in page, key
    for usage in ("-m algo=sac,td3", "resume=", "branch=", "sacrl.report", "sacrl.evaluate",
                  "--hydra-help"):  # fmt: skip
        assert usage in page
    assert "eval.every=2500" in page and "env frames between evaluations" in page  # a comment
    assert "algo.lr=0.0003" in page and "logger      " in page
    assert _help("-h", cwd=tmp_path).stdout == page


@pytest.mark.parametrize("algo", ALGOS)
def test_help_for_an_algo_shows_its_keys_with_their_defaults(algo):
    page = help_page([f"algo={algo}"], CONF)
    node = OmegaConf.to_container(OmegaConf.load(CONF / "algo" / f"{algo}.yaml"))
    for key in _leaves(node):
        key = "networks" if key.startswith("networks.") else key  # one line: a mapping of nodes
        if not key.split(".")[-1].startswith("_"):
            assert f"  algo.{key}=" in page, key
    assert f"algo={algo}" in page


def test_a_key_added_to_the_schema_appears_without_editing_the_help(tmp_path):
    """A new key in the schema (and conf/config.yaml, with its comment) shows up: the page
    reads the schema's models and conf/, no list of its own."""

    class NewEval(Eval):
        warmup: Count

    class NewRun(Run):
        eval: NewEval
        brand_new: bool = False

    conf = tmp_path / "conf"
    shutil.copytree(CONF, conf)
    text = (conf / "config.yaml").read_text()
    text = text.replace("seed: 0\n", "seed: 0\nbrand_new: true   # a setting added to sacrl\n")
    (conf / "config.yaml").write_text(text)
    page = help_page([], conf, run=NewRun)
    assert "  brand_new=true" in page and "a setting added to sacrl" in page
    assert "  +eval.warmup " in page and "integer >= 0" in page  # the schema's, conf/ lacks it
