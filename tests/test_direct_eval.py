"""The evaluation steps make_env's gymnasium env directly instead of through TorchRL's rollout:
the same numbers, every statistic and info key equal, for every native algorithm's policy on
every env; other policies still go through the rollout. Where the env has a ``step_many``,
its episodes run side by side, to the numbers of one after another."""

from __future__ import annotations

import pytest
import torch
from hydra.utils import instantiate
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.algos import SeedView
from sacrl.envs import call_unwrapped, make_env
from sacrl.evaluation import episodes as evaluation
from sacrl.evaluation import evaluate
from sacrl.evaluation.episodes import steps_directly
from tests.conftest import make_cfg
from tests.helpers import ENVS, OPTIONAL_ENVS

NATIVE = ("sac", "td3", "sac_v")


def policy_of(algo: str, env_name: str, *overrides: str):
    cfg = make_cfg(f"algo={algo}", f"env={env_name}", "env.max_episode_steps=60", *overrides)
    env = make_env(cfg.env, seed=3)
    torch.manual_seed(1)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    return cfg, env, SeedView(agent, 0).policy  # what the loop's evaluation gets


def both_paths(monkeypatch, env, policy, info_keys) -> tuple[dict, dict]:
    direct = evaluate(env, policy, episodes=3, seed=11, info_keys=info_keys)
    with monkeypatch.context() as m:
        m.setattr(evaluation, "steps_directly", lambda env, policy: False)
        rollout = evaluate(env, policy, episodes=3, seed=11, info_keys=info_keys)
    return direct, rollout


@pytest.mark.parametrize("env_name", ENVS)
@pytest.mark.parametrize("algo", NATIVE)
def test_direct_evaluation_equals_torchrl_rollout(monkeypatch, algo, env_name):
    if env_name in OPTIONAL_ENVS:
        pytest.importorskip(OPTIONAL_ENVS[env_name])
    cfg, env, policy = policy_of(algo, env_name)
    assert steps_directly(env, policy)
    direct, rollout = both_paths(monkeypatch, env, policy, cfg.env.get("info_keys"))
    assert direct == rollout  # bit for bit, every key
    assert set(direct) >= {"eval/return_mean", "eval/return_std", "eval/length_mean"}
    assert direct["eval/return_std"] > 0  # three different episodes, not one repeated


def test_direct_evaluation_with_a_leg_switched_off(monkeypatch):
    """A leg disabled on the eval env (as a switch does it) acts in both paths alike."""
    cfg, env, policy = policy_of("sac", "ant_3leg")
    assert cfg.env.kwargs.disabled_legs  # the 3-leg env: one leg gets no torque
    direct, rollout = both_paths(monkeypatch, env, policy, None)
    _, four_legs, same_policy = policy_of("sac", "ant")  # the same weights, on four legs
    assert direct == rollout
    assert direct != evaluate(four_legs, same_policy, episodes=3, seed=11)


def test_torchrl_policies_go_through_the_rollout():
    cfg, env, policy = policy_of("torchrl_sac", "reacher")
    assert not steps_directly(env, policy)  # a ProbabilisticActor: TorchRL's own rollout
    stats = evaluate(env, policy, episodes=2, seed=0)
    assert stats["eval/length_mean"] == 60


@pytest.mark.parametrize("env_name", ["reacher", "stairs"])
def test_direct_evaluation_of_the_es_mean_policy(monkeypatch, env_name):
    """ES evaluates its mean policy with the same Evaluator: the direct path there too."""
    cfg = make_cfg("algo=es", f"env={env_name}", "env.max_episode_steps=60")
    env = make_env(cfg.env, seed=3)
    policy = instantiate(cfg.algo, _convert_="all")(env, device="cpu").policy
    assert steps_directly(env, policy)
    direct, rollout = both_paths(monkeypatch, env, policy, cfg.env.get("info_keys"))
    assert direct == rollout


def one_after_another(monkeypatch, env, policy, info_keys, episodes=4) -> dict:
    with monkeypatch.context() as m:
        m.setattr(evaluation, "lockstep_episodes", lambda *a: None)
        return evaluate(env, policy, episodes=episodes, seed=5, info_keys=info_keys)


def side_by_side(monkeypatch, env, policy, info_keys, episodes=4) -> dict:
    taken = []
    lockstep = evaluation.lockstep_episodes

    def spy(*a):
        taken.append(lockstep(*a))
        return taken[-1]

    with monkeypatch.context() as m:
        m.setattr(evaluation, "lockstep_episodes", spy)
        stats = evaluate(env, policy, episodes=episodes, seed=5, info_keys=info_keys)
    assert taken
    if taken[0] is None and not rows_alone_on_this_host(env, policy.module):
        pytest.skip("this host's batched matmul gives a row other bits beside other rows: "
                    "the evaluation declines to run side by side (tested below)")  # fmt: skip
    assert taken[0] is not None  # the episodes did run side by side
    return stats


def rows_alone_on_this_host(env, act, rows: int = 10) -> bool:
    """Whether the deterministic forward gives every row of a batch its one-row numbers
    here (what ``lockstep_episodes`` checks before it steps side by side)."""
    obs = torch.randn(rows, env.observation_spec["observation"].shape[-1])
    with torch.no_grad():
        alone = torch.stack([act.deterministic_rows(row[None])[0] for row in obs])
        return all(torch.equal(act.deterministic_rows(obs[:n]), alone[:n]) for n in range(1, rows))


@pytest.mark.parametrize(
    "env_name, overrides",
    [
        ("reacher", ["env.kwargs.tolerance=0.15"]),  # some episodes end early, some run out
        ("ant", []),
        ("ant_3leg", []),
        ("stairs", []),
    ],
)
@pytest.mark.parametrize("algo", NATIVE)
def test_episodes_side_by_side_give_the_one_after_another_numbers(
    monkeypatch, algo, env_name, overrides
):
    """``lockstep_episodes``: every statistic and info key as the episodes one at a time."""
    cfg, env, policy = policy_of(algo, env_name, *overrides)
    keys = cfg.env.get("info_keys")
    lockstep = side_by_side(monkeypatch, env, policy, keys)
    assert lockstep == one_after_another(monkeypatch, env, policy, keys)
    assert lockstep["eval/return_std"] > 0
    if env_name == "reacher":
        assert 1 < lockstep["eval/length_mean"] < 60  # ended at different steps


def test_side_by_side_copies_follow_a_leg_switch_between_evaluations(monkeypatch):
    """The episodes' envs are kept from one evaluation to the next; a leg disabled on the
    eval env in between (as the switch does it) reaches them through each start state."""
    cfg, env, policy = policy_of("sac", "ant")
    four = side_by_side(monkeypatch, env, policy, None)
    call_unwrapped(env, "set_disabled_legs", [1])
    three = side_by_side(monkeypatch, env, policy, None)
    assert three == one_after_another(monkeypatch, env, policy, None) and three != four
    call_unwrapped(env, "set_disabled_legs", [])
    assert side_by_side(monkeypatch, env, policy, None) == four


def test_side_by_side_declines_where_rows_would_not_match_alone(monkeypatch):
    """A host whose batched forward gave a row other numbers than alone: the check on the
    start observations sees it, and the episodes run one after another."""
    cfg, env, policy = policy_of("td3", "ant")
    act = policy.module
    rows = act.deterministic_rows

    def off_when_shared(obs):
        out = rows(obs)
        return out + 1e-6 if obs.ndim == 2 and len(obs) > 2 else out

    monkeypatch.setattr(act, "deterministic_rows", off_when_shared)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        env.set_seed(5)
        assert evaluation.lockstep_episodes(env, policy, 4, []) is None
    assert evaluate(env, policy, episodes=4, seed=5) == one_after_another(
        monkeypatch, env, policy, None
    )


@pytest.mark.parametrize("algo", NATIVE)
def test_two_threads_evaluate_side_by_side_to_the_one_thread_numbers(monkeypatch, algo):
    """The evaluation's forwards run on one torch thread whatever the run's count: at two
    threads, where MKL rounds a batch of rows and one row differently on some hosts (TD3's
    actor on an Intel Xeon), the episodes still run side by side, every statistic is the
    one-thread evaluation's, and the caller's thread count is as it was after. With each
    algo's default networks (the tests' 32-32 ones round alike at any count)."""
    sizes = {"sac": "[256,256]", "sac_v": "[256,256]", "td3": "[400,300]"}[algo]  # defaults
    cfg, env, policy = policy_of(algo, "ant", f"algo.hidden_sizes={sizes}")
    at_one = side_by_side(monkeypatch, env, policy, None)
    lockstep, taken = evaluation.lockstep_episodes, []

    def spy(*a):
        taken.append(lockstep(*a))
        return taken[-1]

    monkeypatch.setattr(evaluation, "lockstep_episodes", spy)
    torch.set_num_threads(2)
    try:
        at_two = evaluate(env, policy, episodes=4, seed=5)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(1)
    assert taken[0] is not None  # side by side at two threads too
    assert at_two == at_one
