"""seeds_per_process=K (issue 8): K SAC or TD3 seeds in one process, one stacked update."""

from __future__ import annotations

import json

import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict

from sacrl import checkpoint as ckpt
from sacrl.algos.sac_fused import KEYS, FusedSAC
from sacrl.algos.sac_seeds import SeedStackedSAC
from sacrl.algos.td3_fused import FusedTD3
from sacrl.algos.td3_seeds import SeedStackedTD3
from sacrl.app import config_dir
from sacrl.envs import make_env
from sacrl.errors import ConfigError
from sacrl.loops.offpolicy import opened_run
from sacrl.loops.offpolicy.seeds import seed_config
from sacrl.reporting.runs import find_runs, group_runs
from sacrl.run import train
from tests.conftest import make_cfg
from tests.helpers import algo_state, assert_close_rounded, assert_trained_alike, flat_params, rows

GROUP = ["seeds_per_process=2", "total_frames=400", "eval_every=200", "ckpt_every=200"]


ALGOS = pytest.mark.parametrize("algo", ["algo=sac", "algo=td3"])


@ALGOS
def test_a_seed_does_not_depend_on_the_seeds_beside_it(tmp_path, algo):
    """Seed 1 beside seed 0 (first of its group) and beside seed 2 (second of its group):
    the same metrics and the same final state, bit for bit; and what a lone run of seed 1
    gives, up to float rounding of the stacked reductions."""
    train(make_cfg(algo, *GROUP, "seed=0"), tmp_path / "a")
    train(make_cfg(algo, *GROUP, "seed=1"), tmp_path / "b")
    beside_0, beside_2 = tmp_path / "a" / "seed1", tmp_path / "b" / "seed1"
    assert rows(beside_0) == rows(beside_2)
    assert torch.equal(flat_params(beside_0), flat_params(beside_2))
    assert rows(tmp_path / "a" / "seed0") != rows(beside_0)  # the seeds do differ

    lone = tmp_path / "lone"
    train(make_cfg(algo, *GROUP[1:], "seed=1"), lone)
    assert [r["frames"] for r in rows(lone)] == [r["frames"] for r in rows(beside_0)]
    updates = int(rows(lone)[-1]["updates"])
    lr = make_cfg(algo).algo.lr
    assert_trained_alike(algo_state(beside_0), algo_state(lone), steps=updates, terms=32, lr=lr)
    evals = [
        (float(a["eval/return_mean"]), float(b["eval/return_mean"]))
        for a, b in zip(rows(beside_0), rows(lone), strict=True)
        if a["eval/return_mean"]
    ]
    assert len(evals) == 2
    for mine, alone in evals:
        assert mine == pytest.approx(alone, rel=1e-3)


@ALGOS
def test_each_seed_writes_a_run_folder_like_a_lone_run(tmp_path, algo):
    summary = train(make_cfg(algo, *GROUP, "seed=3"), tmp_path / "g")
    assert summary["status"] == "done" and summary["frames"] == 400
    root = tmp_path / "g"
    assert json.loads((root / "seed_group.json").read_text())["seeds"] == [3, 4]
    lone = tmp_path / "lone"
    train(make_cfg(algo, *GROUP[1:], "seed=3"), lone)
    for seed in (3, 4):
        folder = root / f"seed{seed}"
        saved = OmegaConf.load(folder / "config.yaml")
        assert saved.seed == seed and saved.seeds_per_process == 1
        assert json.loads((folder / "status.json").read_text())["status"] == "done"
        assert list(rows(folder)[0]) == list(rows(lone)[0])  # the same columns
        assert ckpt.load(folder / "ckpt" / ckpt.LAST)["counters"]["frames"] == 400
    # A report of the group's folder sees two seeds of one experiment, not the group.
    groups, _ = group_runs(find_runs([root]))
    assert len(groups) == 1 and sorted(groups[0].seeds) == [3, 4]
    # A seed's checkpoint is a lone run's: the seed goes on alone from where it stopped.
    folder = root / "seed4"
    cfg = OmegaConf.load(folder / "config.yaml")
    cfg.total_frames, cfg.resume = 500, str(folder)
    assert train(cfg, folder)["frames"] == 500
    assert int(rows(folder)[-1]["frames"]) == 500


@ALGOS
def test_group_resume_continues_exactly(tmp_path, algo):
    """A group stopped at 210 frames (mid-episode: Reacher episodes are 50 frames long)
    and resumed to 420 equals one group run straight to 420, for every seed."""
    common = [algo, *GROUP[:1], "frames_per_batch=30", "eval_every=210", "ckpt_every=210"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    train(make_cfg(*common, "total_frames=420"), whole)
    train(make_cfg(*common, "total_frames=210"), split)
    train(make_cfg(*common, "total_frames=420", f"resume={split}"), split)
    for seed in (0, 1):
        assert rows(split / f"seed{seed}") == rows(whole / f"seed{seed}")
        assert torch.equal(flat_params(split / f"seed{seed}"), flat_params(whole / f"seed{seed}"))


@pytest.mark.parametrize("batch", [33, 8])
def test_stacked_update_equals_each_seeds_own_update(batch):
    """Three lone FusedSACs (different weights) and the group made from them, one update on
    each seed's own batch with the same noise: the same losses, parameters and Adam moments
    (twice, so the second update starts from moments the group converted)."""
    lones, group = lones_and_group(FusedSAC, SeedStackedSAC)
    for step in range(2):
        batches = [_batch(batch, seed=10 * step + k) for k in range(3)]
        noise = []
        for k, (lone, b) in enumerate(zip(lones, batches, strict=True)):
            torch.manual_seed(1000 + 10 * step + k)  # the noise a lone update draws ...
            expected = lone.update(b)
            torch.manual_seed(1000 + 10 * step + k)  # ... drawn again for the group
            noise.append(group.draw_noise(1, batch)[0])
            lone.expected = expected
        out = group.update(batches, torch.stack(noise))
        tol = dict(steps=step + 1, terms=batch)
        for k, lone in enumerate(lones):
            got = dict(zip(KEYS, out[k], strict=True))
            for key in KEYS:
                assert_close_rounded(got[key], lone.expected[key], **tol)
            mine, theirs = group.seed_state(k), lone.state_dict()
            for net in ("actor", "q", "q_target"):
                for name, value in theirs[net].items():
                    assert_close_rounded(mine[net][name], value, **tol)
            torch.testing.assert_close(mine["log_alpha"], theirs["log_alpha"])
            for i, moments in theirs["optimizer"]["state"].items():
                for m in ("step", "exp_avg", "exp_avg_sq"):
                    assert_close_rounded(mine["optimizer"]["state"][i][m], moments[m], **tol)


def test_stacked_td3_update_equals_each_seeds_own_update():
    """Three lone FusedTD3s and the group made from them, three updates (policy_delay 2:
    actor and target steps on the first and the third) on each seed's own batch with the
    same smoothing noise: the same losses, parameters, targets, Adam moments and counter."""
    lones, group = lones_and_group(FusedTD3, SeedStackedTD3)
    for step in range(3):
        batches = [_batch(33, seed=10 * step + k) for k in range(3)]
        noise, expected = [], []
        for k, (lone, b) in enumerate(zip(lones, batches, strict=True)):
            torch.manual_seed(1000 + 10 * step + k)  # the noise a lone update draws ...
            expected.append(lone.update(b))
            torch.manual_seed(1000 + 10 * step + k)  # ... drawn again for the group
            noise.append(group.draw_noise(1, 33)[0])
        out = group.update(batches, torch.stack(noise))
        tol = dict(steps=step + 1, terms=33)
        for k, lone in enumerate(lones):
            for key, value in zip(SeedStackedTD3.keys, out[k], strict=True):
                assert_close_rounded(value, expected[k][key], **tol)
            mine, theirs = group.seed_state(k), lone.state_dict()
            assert mine["updates"] == theirs["updates"] == step + 1
            for net in ("actor", "actor_target", "q", "q_target"):
                for name, value in theirs[net].items():
                    assert_close_rounded(mine[net][name], value, **tol)
            for opt in ("actor_optimizer", "critic_optimizer"):
                for i, moments in theirs[opt]["state"].items():
                    for m in ("step", "exp_avg", "exp_avg_sq"):
                        assert_close_rounded(mine[opt]["state"][i][m], moments[m], **tol)
    assert not torch.equal(group.flat_actor_target, group.flat_actor)  # targets lag


def lones_and_group(lone_cls, stack_cls, k: int = 3):
    """k lone algorithms on Reacher with different weights, and the group loaded from them."""
    env = make_env(OmegaConf.load(config_dir() + "/env/reacher.yaml"), seed=0)
    lones = []
    for seed in range(k):
        torch.manual_seed(seed)
        lones.append(lone_cls(env, hidden_sizes=(16, 16)))
    torch.manual_seed(99)
    group = stack_cls(lone_cls(env, hidden_sizes=(16, 16)), k)
    for i, lone in enumerate(lones):
        group.load_seed_state(i, lone.state_dict())
    return lones, group


def _batch(n: int, seed: int) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        {
            "observation": torch.randn(n, 10, generator=g),
            "action": torch.rand(n, 2, generator=g) * 2 - 1,
            "next": {
                "observation": torch.randn(n, 10, generator=g),
                "reward": torch.randn(n, 1, generator=g),
                "terminated": torch.rand(n, 1, generator=g) < 0.2,
            },
        },
        batch_size=[n],
    )


@pytest.mark.parametrize(
    "overrides,words",
    [
        (["seeds_per_process=0"], "seeds_per_process=0"),
        (["seeds_per_process=2", "algo=sac_v"], "seeds_per_process=2"),
        (["seeds_per_process=2", "algo=td3", "algo.impl=torchrl"], "'td3', impl='torchrl'"),
        (["seeds_per_process=2", "algo.impl=torchrl"], "impl='torchrl'"),
    ],
)
def test_bad_seed_group_settings_name_the_key(overrides, words, tmp_path):
    with pytest.raises(ConfigError, match="seeds_per_process") as err:
        train(make_cfg(*overrides), tmp_path / "run")
    assert words in str(err.value)
    assert not (tmp_path / "run").exists()


def test_every_seed_of_a_group_can_start_from_init_from(tmp_path):
    """init_from with a group: each seed starts from the other run's networks (a lone
    run's checkpoint), and then trains on its own."""
    lone = tmp_path / "lone"
    train(make_cfg("total_frames=200", "ckpt_every=200", "eval_every=0"), lone)
    start = ckpt.load(lone / "ckpt" / ckpt.LAST)["algo"]
    cfg = make_cfg(*GROUP, f"init_from={lone}", "total_frames=100", "init_random_frames=100")
    with opened_run(cfg, tmp_path / "g") as loop:
        for k in range(2):
            state = loop.group.seed_state(k)
            for net in ("actor", "q", "q_target"):
                for name, value in start[net].items():
                    torch.testing.assert_close(state[net][name], value, rtol=0, atol=0)


def test_seed_config_is_a_lone_runs_with_its_own_wandb_name():
    cfg = make_cfg("seeds_per_process=3", "seed=5", "logger=wandb", "+logger.wandb.name=job")
    one = seed_config(cfg, 6, first=False)
    assert one.seed == 6 and one.seeds_per_process == 1 and one.progress is False
    assert one.logger.wandb.name == "job,seed=6"
    assert seed_config(cfg, 5, first=True).progress == cfg.progress
