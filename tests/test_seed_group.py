"""seeds_per_process=K (issue 8): K seeds of sac, td3 or sac_v in one process, one update of
the algorithm written for K >= 1 seeds."""

from __future__ import annotations

import json

import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict

from sacrl import checkpoint as ckpt
from sacrl.app import config_dir
from sacrl.envs import make_env
from sacrl.errors import ConfigError, FolderInUse
from sacrl.loops.offpolicy import opened_run
from sacrl.loops.offpolicy.seeds import seed_config
from sacrl.reporting.runs import find_runs, group_runs
from sacrl.resuming import RESUMES
from sacrl.run import train
from sacrl.rundir import held
from tests.conftest import make_cfg
from tests.helpers import (
    algo_state,
    assert_close_rounded,
    assert_trained_alike,
    build_algo,
    flat_params,
    leaves,
    rows,
)

GROUP = ["runtime.seeds_per_process=2", "total_frames=400", "eval.every=200", "ckpt_every=200"]


ALGOS = pytest.mark.parametrize("algo", ["algo=sac", "algo=td3", "algo=sac_v"])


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
        assert saved.seed == seed and saved.runtime.seeds_per_process == 1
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
    common = [algo, *GROUP[:1], "offpolicy.frames_per_batch=30", "eval.every=210", "ckpt_every=210"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    train(make_cfg(*common, "total_frames=420"), whole)
    train(make_cfg(*common, "total_frames=210"), split)
    train(make_cfg(*common, "total_frames=420", f"resume={split}"), split)
    for seed in (0, 1):
        assert rows(split / f"seed{seed}") == rows(whole / f"seed{seed}")
        assert torch.equal(flat_params(split / f"seed{seed}"), flat_params(whole / f"seed{seed}"))


@pytest.mark.parametrize(
    "name,batch,steps", [("sac", 33, 2), ("sac", 8, 2), ("td3", 33, 3), ("sac_v", 33, 2)]
)
def test_k3_equals_three_k1_runs(name, batch, steps):
    """Three algorithms of one seed (different weights) and the K = 3 algorithm loaded from
    them, updates on each seed's own batch with the same noise: the same losses,
    parameters, targets, Adam moments and counters (the second step on, from moments the
    group took in; TD3: actor and target steps on the first and the third)."""
    env = make_env(OmegaConf.load(config_dir() + "/env/reacher.yaml"), seed=0)
    lones = []
    for seed in range(3):
        torch.manual_seed(seed)
        lones.append(build_algo(name, env, hidden_sizes=(16, 16)))
    torch.manual_seed(99)
    group = build_algo(name, env, hidden_sizes=(16, 16), seeds=3)
    for k, lone in enumerate(lones):
        group.load_seed_state(k, lone.seed_state(0))
    for step in range(steps):
        batches = [_batch(batch, seed=10 * step + k) for k in range(3)]
        noise, expected = [], []
        for k, (lone, b) in enumerate(zip(lones, batches, strict=True)):
            torch.manual_seed(1000 + 10 * step + k)
            noise.append(lone.draw_noise(1, batch)[0])
            expected.append(lone.update([b], [noise[-1]])[0])
        out = group.update(batches, noise)
        tol = dict(steps=step + 1, terms=batch)
        for k, lone in enumerate(lones):
            for key in group.keys:
                assert_close_rounded(out[k][key], expected[k][key], **tol)
            mine, theirs = group.seed_state(k), lone.seed_state(0)
            assert mine.get("updates") == theirs.get("updates")
            mine, theirs = dict(leaves(mine)), dict(leaves(theirs))
            assert mine.keys() == theirs.keys()
            for key, value in theirs.items():
                assert_close_rounded(mine[key], value, **tol, msg=key)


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
        (["runtime.seeds_per_process=0"], "runtime.seeds_per_process=0"),
        (["runtime.seeds_per_process=2", "algo=torchrl_td3"], "TorchRLLoss) trains one seed"),
        (["runtime.seeds_per_process=2", "algo=redq"], "TorchRLLoss) trains one seed"),
        (
            [
                "runtime.seeds_per_process=2",
                "algo=es",
                "algo.population=4",
                "eval.every=0",
            ],
            "make_es) trains one seed",
        ),  # fmt: skip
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
    train(make_cfg("total_frames=200", "ckpt_every=200", "eval.every=0"), lone)
    start = ckpt.load(lone / "ckpt" / ckpt.LAST)["algo"]
    cfg = make_cfg(
        *GROUP, f"init_from={lone}", "total_frames=100", "offpolicy.init_random_frames=100"
    )
    with opened_run(cfg, tmp_path / "g") as loop:
        for k in range(2):
            state = loop.group.seed_state(k)
            for net in ("actor", "q", "q_target"):
                for name, value in start[net].items():
                    torch.testing.assert_close(state[net][name], value, rtol=0, atol=0)


def test_seed_config_is_a_lone_runs_with_its_own_wandb_name():
    cfg = make_cfg("runtime.seeds_per_process=3", "seed=5", "logger=wandb",
                   "+logger.wandb.name=job", "progress=true")  # fmt: skip
    one = seed_config(cfg, 6, first=False)
    assert one.seed == 6 and one.runtime.seeds_per_process == 1 and one.progress is False
    assert one.logger.wandb.name == "job,seed=6"
    assert seed_config(cfg, 5, first=True).progress is True  # one bar: the first seed's


def test_a_group_holds_each_seed_folder(tmp_path):
    """A lone resume of a group's seed running elsewhere: the group's resume stops with one
    line naming the seed's folder, and changes nothing in either."""
    run = tmp_path / "g"
    train(make_cfg(*GROUP, "total_frames=200", "eval.every=200"), run)
    before = {p: (run / p / "status.json").read_text() for p in (".", "seed0", "seed1")}
    with held(run / "seed1"):  # as `python -m sacrl resume=<g>/seed1` would
        with pytest.raises(FolderInUse, match="seed1 is in use"):
            train(make_cfg(*GROUP, "total_frames=400", f"resume={run}"), run)
    assert {p: (run / p / "status.json").read_text() for p in before} == before
    assert OmegaConf.load(run / "config.yaml").total_frames == 200
    assert not (run / RESUMES).exists()


def test_a_group_resume_rewrites_each_seed_config(tmp_path):
    run = tmp_path / "g"
    train(make_cfg(*GROUP, "total_frames=200", "eval.every=200"), run)
    train(make_cfg(*GROUP, "total_frames=400", "eval.every=200", f"resume={run}"), run)
    for seed in (0, 1):
        folder = run / f"seed{seed}"
        saved = OmegaConf.load(folder / "config.yaml")
        assert (saved.total_frames, saved.seed, saved.runtime.seeds_per_process) == (400, seed, 1)
        (entry,) = [json.loads(line) for line in (folder / RESUMES).read_text().splitlines()]
        assert entry["changed"] == {"total_frames": [200, 400]}
        assert json.loads((folder / "status.json").read_text())["status"] == "done"
