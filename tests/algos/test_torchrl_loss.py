"""The TorchRL adapter: two objectives sacrl has no native code for, REDQ and DDPG, each a
YAML file, learn Reacher in a short run; the adapter trains one seed a process."""

from __future__ import annotations

import pytest
import torch

from sacrl.envs import make_env
from sacrl.evaluation import evaluate
from sacrl.loops.offpolicy import opened_run
from tests.conftest import make_cfg
from tests.helpers import build_algo, rows

RANDOM_RETURN = -43.0  # uniform random actions on Reacher, per 50-step episode
SHORT = [
    "algo.hidden_sizes=[64,64]",
    "total_frames=3000",
    "offpolicy.init_random_frames=500",
    "offpolicy.batch_size=64",
    "offpolicy.buffer_size=10000",
    "eval.every=3000",
    "eval.episodes=5",
    "offpolicy.log_every=1000",
    "ckpt_every=0",
]


@pytest.mark.slow  # about 110 s for both; CI runs the slow tests after the default suite
@pytest.mark.parametrize("algo", ["redq", "ddpg"])
def test_a_torchrl_objective_from_yaml_learns_reacher(algo, tmp_path):
    """3000 frames (2500 updates): the deterministic policy beats a random one and the
    untrained policy it started from by far (seed 0: REDQ -62.6 -> -10.3, DDPG -41.2 ->
    -13.3; SAC reaches -6.7 at 10k frames, bench/results/learning.md)."""
    cfg = make_cfg(f"algo={algo}", *SHORT)
    with opened_run(cfg, tmp_path) as loop:
        evaluator = loop.lanes[0].evaluator
        policy = loop.lanes[0].algo.policy
        start = evaluate(evaluator.env, policy, 5, evaluator.seed, {})["eval/return_mean"]
        assert loop.run() == "done"
    final = float(rows(tmp_path)[-1]["eval/return_mean"])
    assert final > RANDOM_RETURN and final > start + 10, (start, final)


@pytest.mark.parametrize("algo", ["redq", "ddpg"])
def test_a_torchrl_objective_from_yaml_runs_and_updates_its_networks(algo, tmp_path):
    """The default suite's short form of the learning test above: 400 frames, 200 updates
    of small networks, to the end of the run, every parameter of the loss moved."""
    tiny = ["algo.hidden_sizes=[16,16]", "offpolicy.batch_size=16", "eval.episodes=1"]
    cfg = make_cfg(
        f"algo={algo}",
        *SHORT,
        *tiny,
        "total_frames=400",
        "offpolicy.init_random_frames=200",
        "eval.every=400",
        "offpolicy.log_every=200",
    )
    with opened_run(cfg, tmp_path) as loop:
        params = dict(loop.lanes[0].algo.algo.loss.named_parameters())
        before = {k: v.detach().clone() for k, v in params.items()}
        assert loop.run() == "done"
    moved = [k for k, v in params.items() if not torch.equal(v, before[k])]
    assert before and len(moved) == len(before), sorted(set(before) - set(moved))
    assert len(rows(tmp_path)) >= 2


def test_the_adapter_trains_one_seed_a_process():
    env = make_env(make_cfg().env, seed=0)
    with pytest.raises(ValueError, match="runtime.seeds_per_process=2"):
        build_algo("redq", env, seeds=2)
    algo = build_algo("ddpg", env, hidden_sizes=(8, 8))
    assert algo.draw_noise(3, 16) is None  # the loss draws its own noise
    assert "action_spec" not in algo.loss.__dict__  # DDPGLoss takes none: not passed
    assert torch.is_tensor(build_algo("redq", env, hidden_sizes=(8, 8)).loss.target_entropy)
