"""Run folders written by sacrl before its algorithms were written once (commit 77df27d, the
code the Ant studies train with; ``tests/data/old_runs/make.py`` made them): they resume
as that code resumes them, serve as ``init_from`` and load in ``sacrl.evaluate``; a folder
of the retired ``algo.impl=torchrl`` stops with one line naming the converter.

"As that code resumes them": bit for bit on the Intel Xeon host that made the fixtures. On
another CPU (an AMD EPYC host here) MKL's kernels and MuJoCo round differently, so about a
third of the parameters' entries differ in the last bits after the resume's 125 updates
(at most 7e-7 of a tensor's scale, measured) and a return by one float32 ulp: the resumed
numbers are compared within float32 rounding over those updates, the counters exactly."""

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
from tests.helpers import assert_rows_close, assert_trained_alike, leaves, rows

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


def assert_old_rows(folder, want: list[dict], steps: int, terms: int) -> None:
    """The old code's rows, but for the final evaluation this code adds at the budget (the
    old code evaluated only on its eval_every schedule)."""
    got = rows(folder)
    assert got[-1]["eval/return_mean"] and not want[-1]["eval/return_mean"]
    final = {k: ("" if k.startswith("eval/") else v) for k, v in got[-1].items()}
    assert_rows_close([*got[:-1], final], want, steps=steps, terms=terms)


def assert_resumed_alike(state: dict, want: dict, cfg) -> None:
    """The resumed algorithm's state against the old code's: integers (counters) equal,
    every float tensor within the rounding of the resume's updates."""
    got, want = dict(leaves(state)), dict(leaves(want))
    assert got.keys() == want.keys()
    floats = {k for k, v in want.items() if v.is_floating_point()}
    for key in want.keys() - floats:
        assert torch.equal(got[key], want[key]), key
    steps, terms = resume_steps(cfg)
    pick = lambda d: {k: d[k] for k in sorted(floats)}  # noqa: E731
    assert_trained_alike(pick(got), pick(want), steps=steps, terms=terms, lr=cfg.algo.lr)


def resume_steps(cfg) -> tuple[int, int]:
    """(updates, terms of a loss's sum) of a fixture's run to 150 frames: one update a frame
    after the warm-up, over minibatches of ``batch_size``."""
    return 150 - int(cfg.offpolicy.init_random_frames), int(cfg.offpolicy.batch_size)


def assert_same_tensors(got: dict, want: dict) -> None:
    got, want = dict(leaves(got)), dict(leaves(want))
    assert got.keys() == want.keys()
    for key, value in want.items():
        assert torch.equal(got[key], value), key


@pytest.mark.parametrize("name", ["sac", "td3", "sac_v", "sac_k2"])
def test_an_old_run_folder_resumes_as_the_old_code_resumes_it(name, tmp_path):
    """Resumed from 100 to 150 frames: the metrics rows and the algorithm's state (networks,
    targets, temperature, Adam's moments) are the old code's (see the module's note)."""
    run = unpacked(name, tmp_path / name)
    cfg = resumed_config(run, ["total_frames=150"])  # as `python -m sacrl resume=<run>` does
    assert train(cfg, run)["frames"] == 150
    for sub, want in expected(name).items():
        if sub == "commit":
            continue
        folder = run / sub
        assert_old_rows(folder, want["rows"], *resume_steps(cfg))
        state = ckpt.load(folder / "ckpt" / ckpt.LAST)["algo"]
        assert_resumed_alike(state, want["algo"], cfg)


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
    assert_old_rows(run, want["rows"], *resume_steps(cfg))
    got = ckpt.load(run / "ckpt" / ckpt.LAST)["algo"]
    assert_resumed_alike(got["loss"], want["algo"]["loss"], cfg)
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
