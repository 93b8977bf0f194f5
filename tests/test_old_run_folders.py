"""Run folders written by sacrl before its algorithms were written once (commit 77df27d, the
code the Ant studies train with; ``tests/data/old_runs/make.py`` made them): they resume
exactly as that code resumes them, serve as ``init_from`` and load in ``sacrl.evaluate``; a
folder of the retired ``algo.impl=torchrl`` stops with one line naming the converter."""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import pytest
import torch

from sacrl import checkpoint as ckpt
from sacrl import convert
from sacrl.evaluate import load_policy
from sacrl.loops.offpolicy import opened_run
from sacrl.resuming import resumed_config
from sacrl.run import train
from tests.conftest import make_cfg
from tests.helpers import leaves, rows

OLD = Path(__file__).parent / "data" / "old_runs"


def unpacked(name: str, dest: Path) -> Path:
    """A copy of the fixture folder ``name`` with its gzipped checkpoints unpacked."""
    shutil.copytree(OLD / name, dest, ignore=shutil.ignore_patterns("expected.pt.gz"))
    for packed in dest.rglob("*.pt.gz"):
        packed.with_suffix("").write_bytes(gzip.decompress(packed.read_bytes()))
        packed.unlink()
    return dest


def expected(name: str) -> dict:
    return torch.load(gzip.open(OLD / name / "expected.pt.gz"), weights_only=False)


def assert_old_rows(folder, want: list[dict]) -> None:
    """The old code's rows, but for the final evaluation this code adds at the budget (the
    old code evaluated only on its eval_every schedule)."""
    got = rows(folder)
    assert got[-1]["eval/return_mean"] and not want[-1]["eval/return_mean"]
    final = {k: ("" if k.startswith("eval/") else v) for k, v in got[-1].items()}
    assert [*got[:-1], final] == want


def assert_same_tensors(got: dict, want: dict) -> None:
    got, want = dict(leaves(got)), dict(leaves(want))
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert torch.equal(got[key], value), key


@pytest.mark.parametrize("name", ["sac", "td3", "sac_v", "sac_k2"])
def test_an_old_run_folder_resumes_as_the_old_code_resumes_it(name, tmp_path):
    """Resumed from 100 to 150 frames: the metrics rows and the algorithm's state (networks,
    targets, temperature, Adam's moments) are the old code's, bit for bit."""
    run = unpacked(name, tmp_path / name)
    cfg = resumed_config(run, ["total_frames=150"])  # as `python -m sacrl resume=<run>` does
    assert train(cfg, run)["frames"] == 150
    for sub, want in expected(name).items():
        if sub == "commit":
            continue
        folder = run / sub
        assert_old_rows(folder, want["rows"])
        assert_same_tensors(ckpt.load(folder / "ckpt" / ckpt.LAST)["algo"], want["algo"])


@pytest.mark.parametrize("name", ["sac", "td3", "sac_v"])
def test_an_old_checkpoint_serves_as_init_from(name, tmp_path):
    """A new run (the new config of that algo) starts from an old run's networks and
    optimiser state, all of it."""
    run = unpacked(name, tmp_path / name)
    cfg = make_cfg(f"algo={name}", "algo.hidden_sizes=[8,8]", f"init_from={run}")
    with opened_run(cfg, tmp_path / "new") as loop:
        state = loop.group.seed_state(0)
    assert_same_tensors(state, ckpt.load(run / "ckpt" / ckpt.LAST)["algo"])


def test_an_old_run_folder_loads_in_evaluate(tmp_path):
    run = unpacked("td3", tmp_path / "td3")
    _, _, algo, counters = load_policy(run)
    assert counters["frames"] == 100
    state = ckpt.load(run / "ckpt" / ckpt.LAST)["algo"]
    assert_same_tensors(algo.state_dict()["actor"], state["actor"])


def test_an_old_torchrl_run_folder_names_its_version_and_the_converter(tmp_path):
    run = unpacked("sac_torchrl", tmp_path / "old")
    cfg = resumed_config(run, [])  # as `python -m sacrl resume=<run>` does
    with pytest.raises(Exception, match="written by sacrl 0.1") as err:
        train(cfg, run)
    assert "python -m sacrl.convert" in str(err.value)


def test_the_converter_makes_an_old_torchrl_sac_folder_resume_as_the_old_code(tmp_path):
    """python -m sacrl.convert: the folder becomes algo=torchrl_sac's and resumes to the
    numbers the old code gives (the same TorchRL loss, optimiser groups and target update)."""
    run = unpacked("sac_torchrl", tmp_path / "old")
    assert convert.main([str(run)]) == 0
    cfg = resumed_config(run, [])  # as `python -m sacrl resume=<run>` does
    assert cfg.algo._target_.endswith("TorchRLLoss") and (run / "config.yaml.sacrl-0.1").exists()
    cfg.total_frames = 150
    assert train(cfg, run)["frames"] == 150
    want = expected("sac_torchrl")[""]
    assert_old_rows(run, want["rows"])
    got = ckpt.load(run / "ckpt" / ckpt.LAST)["algo"]
    assert_same_tensors(got["loss"], want["algo"]["loss"])
    assert convert.main([str(run)]) == 0  # converted already: nothing to do


def test_the_converter_makes_an_old_torchrl_td3_folder_resume(tmp_path):
    """TD3's two optimisers become the adapter's one; its counter and last actor loss come
    along. (The adapter's second pass draws TD3Loss's smoothing noise again, so the numbers
    part from the old code's after the first actor step.)"""
    run = unpacked("td3_torchrl", tmp_path / "old")
    old = ckpt.load(run / "ckpt" / ckpt.LAST)["algo"]
    assert convert.main([str(run)]) == 0
    cfg = resumed_config(run, [])  # as `python -m sacrl resume=<run>` does
    with opened_run(cfg, run) as loop:
        state = loop.group.seed_state(0)
    assert state["updates"] == old["updates"] and "loss_actor" in state["last"]
    moments = [s["exp_avg"] for s in state["optimizer"]["state"].values()]
    old_moments = [s["exp_avg"] for o in ("actor_optimizer", "critic_optimizer")
                   for s in old[o]["state"].values()]  # fmt: skip
    assert all(torch.equal(a, b) for a, b in zip(moments, old_moments, strict=True))
    cfg.total_frames = 150
    assert train(cfg, run)["frames"] == 150


def test_an_unknown_old_impl_is_named():
    from sacrl.algos.sac import make_sac

    with pytest.raises(ValueError, match="algo.impl='jax' is invalid"):
        make_sac(None, impl="jax")
