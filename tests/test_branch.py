"""``branch=<run>[@frames]``: a new folder that continues another run's whole state, with
the leg schedule, the budget and the periods free to change and the lineage recorded."""

from __future__ import annotations

import json

import pytest
import torch
from omegaconf import OmegaConf

from sacrl.errors import ConfigError
from sacrl.resuming import branched_config
from sacrl.run import train
from tests.conftest import TINY, make_cfg
from tests.helpers import algo_state, rows, sacrl


def test_a_branch_with_nothing_changed_goes_on_as_its_trunk_would(tmp_path):
    trunk, branch, whole = tmp_path / "trunk", tmp_path / "branch", tmp_path / "whole"
    train(make_cfg(), trunk)  # 300 frames
    train(branched_config(str(trunk), ["total_frames=600"]), branch)
    train(make_cfg("total_frames=600"), whole)
    assert rows(branch) == rows(whole)  # the trunk's rows up to 300, then its own
    a, b = algo_state(branch), algo_state(whole)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    record = json.loads((branch / "branch.json").read_text())
    assert record["parent"] == str(trunk.resolve()) and record["frames"] == 300
    assert record["changed"] == {"total_frames": [300, 600]}
    assert OmegaConf.load(branch / "config.yaml").branch == str(trunk)


def test_a_branch_disables_a_leg_and_records_its_parent(tmp_path):
    trunk, branch = tmp_path / "trunk", tmp_path / "three_legs"
    out = sacrl(*TINY, "env=ant", f"hydra.run.dir={trunk}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    out = sacrl(f"branch={trunk}", "+env.kwargs.disabled_legs=[1]", "total_frames=600",
                f"hydra.run.dir={branch}", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert list(OmegaConf.load(branch / "config.yaml").env.kwargs.disabled_legs) == [1]
    record = json.loads((branch / "branch.json").read_text())
    assert record["changed"]["env.kwargs.disabled_legs"] == [None, [1]]
    frames = [int(r["frames"]) for r in rows(branch)]
    assert frames[0] == 100 and frames[-1] == 600 and frames == sorted(frames)


def test_a_branch_may_not_change_what_was_learned_with(tmp_path):
    trunk = tmp_path / "trunk"
    train(make_cfg(), trunk)
    with pytest.raises(ConfigError, match=r"^algo.lr=0.01 is invalid on a branch: its parent"):
        branched_config(str(trunk), ["algo.lr=0.01"])
    out = sacrl(f"branch={trunk}", "seed=4", f"hydra.run.dir={tmp_path / 'b'}", cwd=tmp_path)
    assert out.returncode == 2 and "seed=4 is invalid on a branch" in out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "b").exists()


def test_a_branch_at_a_kept_checkpoints_frame(tmp_path):
    trunk = tmp_path / "trunk"
    train(make_cfg("ckpt_keep_every=150"), trunk)  # ckpt/at_000000150.pt, at_000000300.pt
    assert sorted(p.name for p in (trunk / "ckpt").glob("at_*.pt")) == [
        "at_000000150.pt",
        "at_000000300.pt",
    ]
    train(branched_config(f"{trunk}@150", []), tmp_path / "b")
    assert json.loads((tmp_path / "b" / "branch.json").read_text())["frames"] == 150
    assert [int(r["frames"]) for r in rows(tmp_path / "b")][0] == 100
    with pytest.raises(ConfigError, match=r"keeps no checkpoint at frame 999 \(it has: 150, 300\)"):
        train(branched_config(f"{trunk}@999", []), tmp_path / "c")


def test_a_four_leg_control_branches_from_the_state_right_before_the_leg_switch(tmp_path):
    """Report 001: the trunk disables a leg at a frame; ckpt_keep_every keeps the state right
    before the switch (ckpt/switch_<frames>.pt), and a branch at @switch with the leg
    schedule removed goes on with four legs from there."""
    from sacrl import checkpoint as ckpt

    trunk, control = tmp_path / "trunk", tmp_path / "four_legs"
    legs = ["env=ant_3leg", "+env.disable_at.frames=200", "ckpt_keep_every=150"]
    train(make_cfg(*legs), trunk)
    (kept,) = (trunk / "ckpt").glob("switch_*.pt")
    state = ckpt.load(kept)
    assert state["counters"]["frames"] == 200
    assert [sw["switched"] for sw in state["switches"]] == [False]  # still four legs
    four = ["env.kwargs.disabled_legs=[]", "env.disable_at.frames=null", "total_frames=400"]
    cfg = branched_config(f"{trunk}@switch", four)
    train(cfg, control)
    legs_col = [r.get("working_legs") for r in rows(control) if int(r["frames"]) > 200]
    assert legs_col and all(float(v) == 4 for v in legs_col if v)
    record = json.loads((control / "branch.json").read_text())
    assert record["frames"] == 200 and record["checkpoint"].endswith(kept.name)
    from sacrl.branch import branch_checkpoint

    with pytest.raises(ConfigError, match="kept no checkpoint before an env switch"):
        branch_checkpoint(control, "switch")


def test_the_report_draws_a_trunk_and_its_branch_on_one_frames_axis(tmp_path):
    """A branch's metrics.csv starts with its trunk's rows up to the branch frame, so
    ``sacrl.report trunk branch`` gives two groups that share the trunk's curve up to
    there and part after it."""
    from sacrl.report import make_report

    trunk, branch = tmp_path / "trunk", tmp_path / "three_legs"
    train(make_cfg("env=ant"), trunk)  # 300 frames
    train(branched_config(str(trunk), ["+env.kwargs.disabled_legs=[1]", "total_frames=600"]),
          branch)  # fmt: skip
    record = make_report([trunk, branch], tmp_path / "report")
    assert len(record["groups"]) == 2
    evals = {p: {int(r["frames"]): r["eval/return_mean"] for r in rows(p) if r["eval/return_mean"]}
             for p in (trunk, branch)}  # fmt: skip
    shared = sorted(f for f in evals[trunk] if f <= 300)
    assert shared and all(evals[branch][f] == evals[trunk][f] for f in shared)
    assert max(evals[branch]) == 600 and max(evals[trunk]) == 300
    assert (tmp_path / "report" / "return_frames.png").stat().st_size > 0
