"""``init_from``: a new run starts from another run's algorithm state (networks, targets,
temperature, optimisers) with a fresh buffer and counters; resume wins over it."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl import checkpoint as ckpt
from sacrl.envs import make_env
from sacrl.errors import ConfigError
from sacrl.loops.offpolicy import opened_run
from sacrl.run import train
from tests.conftest import make_cfg, metrics_rows
from tests.helpers import leaves

SHORT = ["env.max_episode_steps=100", "eval.episodes=1", "total_frames=200"]


def flat(tree) -> torch.Tensor:
    return torch.cat([t.flatten().float() for _, t in leaves(tree)])


@torch.no_grad()
def mean_action(policy, obs) -> torch.Tensor:
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        return policy(obs.clone())["action"]


@pytest.fixture(scope="module")
def four_legs(tmp_path_factory):
    """Report 001's first experiment at tiny scale: its folder, an observation, and the
    final policy's action on it."""
    run_dir = tmp_path_factory.mktemp("four_legs")
    cfg = make_cfg("+experiment=ant_4leg", *SHORT)
    obs = make_env(cfg.env, seed=123).reset()
    with opened_run(cfg, run_dir) as loop:
        loop.run()
        action = mean_action(loop.lanes[0].algo.policy, obs)
    return run_dir, obs, action


def test_new_run_starts_from_the_other_runs_networks(four_legs, tmp_path):
    """Train 4 legs, then continue on 3 (issue 4): same policy at the start, fresh rest."""
    source, obs, final_action = four_legs
    cfg = make_cfg("+experiment=ant_3leg_from_start", f"init_from={source}", "seed=1", *SHORT)
    with opened_run(cfg, tmp_path) as loop:
        assert torch.equal(mean_action(loop.lanes[0].algo.policy, obs), final_action)
        old = ckpt.load(source / "ckpt" / ckpt.LAST)["algo"]
        assert torch.equal(flat(loop.lanes[0].algo.state_dict()), flat(old))  # temperature too
        assert loop.counters.frames == 0 and len(loop.lanes[0].buffer) == 0
        loop.run()
    assert ckpt.load(tmp_path / "ckpt" / ckpt.LAST)["counters"]["frames"] == 200
    assert {r["working_legs"] for r in metrics_rows(tmp_path)} == {"3"}


def test_checkpoint_file_works_as_well_as_a_run_folder(four_legs, tmp_path):
    source, obs, final_action = four_legs
    best = source / "ckpt" / ckpt.BEST
    cfg = make_cfg("+experiment=ant_3leg_from_start", f"init_from={best}", *SHORT)
    with opened_run(cfg, tmp_path) as loop:
        expected = ckpt.load(best)["algo"]
        assert torch.equal(flat(loop.lanes[0].algo.state_dict()), flat(expected))


@pytest.mark.parametrize("override", ["algo.hidden_sizes=[16,16]", "algo=td3", "env=reacher"])
def test_mismatched_algo_or_shapes_fail_naming_init_from(four_legs, override, tmp_path):
    source = four_legs[0]
    cfg = make_cfg("env=ant_3leg", f"init_from={source}", override, *SHORT)
    with pytest.raises(ConfigError, match=r"^init_from=.*does not fit"):
        train(cfg, tmp_path)


def test_missing_path_fails_naming_init_from(tmp_path):
    cfg = make_cfg(f"init_from={tmp_path / 'nope'}")
    with pytest.raises(ConfigError, match=r"^init_from=.*no checkpoint"):
        train(cfg, tmp_path / "run")


def test_resume_wins_over_init_from(four_legs, tmp_path):
    """A resumed folder continues from its own checkpoint; init_from is not read again."""
    source = four_legs[0]
    common = ["+experiment=ant_3leg_from_start", *SHORT]
    train(make_cfg(*common, f"init_from={source}", "total_frames=100", "eval.every=50"), tmp_path)
    own = flat(ckpt.load(tmp_path / "ckpt" / ckpt.LAST)["algo"])
    with opened_run(make_cfg(*common, f"init_from={tmp_path / 'gone'}"), tmp_path) as loop:
        assert loop.counters.frames == 100
        assert torch.equal(flat(loop.lanes[0].algo.state_dict()), own)
