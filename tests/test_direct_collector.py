"""The training batches step make_env's gymnasium env directly (DirectCollector) instead of
through TorchRL's Collector: every key of every batch equal, random warm-up and policy
batches, terminations, time limits and step infos, the same draws from the global RNG; a
checkpoint's carrier crosses between the two; other pairs still use TorchRL's Collector."""

from __future__ import annotations

import pytest
import torch
from hydra.utils import instantiate
from torchrl.collectors import Collector

from sacrl import envs
from sacrl.algos import SeedView
from sacrl.loops.offpolicy import collect
from sacrl.loops.offpolicy.collect import DirectCollector, carrier_of, load_carrier
from tests.conftest import make_cfg
from tests.helpers import ENVS, OPTIONAL_ENVS

BATCHES = 12  # 600 frames: 2 random batches (init_random_frames 100), then the policy's


def pair(algo: str, env_name: str, *overrides: str):
    cfg = make_cfg(f"algo={algo}", f"env={env_name}", *overrides)
    env = envs.make_train_env(cfg.env, seed=5)
    torch.manual_seed(1)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    return cfg, env, SeedView(agent, 0).policy  # what the loop's collector gets


def new_collector(cfg, env, policy, direct: bool):
    if direct:
        collector = collect.make_collector(cfg, env, policy, "cpu", frames_done=0)
        assert isinstance(collector, DirectCollector)
        return collector
    return collect.torchrl_collector(  # what make_collector builds for other pairs
        env, policy, cfg.offpolicy.frames_per_batch, cfg.offpolicy.init_random_frames, "cpu"
    )


def batches(algo: str, env_name: str, direct: bool, *overrides: str, n: int = BATCHES):
    """``n`` batches of one collector, its carrier, the global RNG state after, and it."""
    cfg, env, policy = pair(algo, env_name, *overrides)
    torch.manual_seed(7)
    collector = new_collector(cfg, env, policy, direct)
    source = iter(collector)
    out = torch.cat([next(source) for _ in range(n)])
    return out, carrier_of(collector), torch.get_rng_state(), collector


def assert_same_batches(direct, torchrl) -> None:
    keys = list(direct.keys(True, True))
    assert {"observation", "action", ("next", "observation"), ("next", "reward"),
            ("next", "done"), ("next", "episode_reward")} <= set(keys)  # fmt: skip
    for key in keys:
        a, b = direct[key], torchrl[key]
        assert a.dtype == b.dtype and a.shape == b.shape, key
        assert torch.equal(a, b), key


@pytest.mark.parametrize("env_name", ENVS)
@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_direct_batches_equal_torchrl_collector(algo, env_name):
    if env_name in OPTIONAL_ENVS:
        pytest.importorskip(OPTIONAL_ENVS[env_name])
    short = "env.max_episode_steps=40"  # time limits inside the window on every env
    direct, d_carrier, d_rng, _ = batches(algo, env_name, True, short)
    torchrl, t_carrier, t_rng, _ = batches(algo, env_name, False, short)
    assert_same_batches(direct, torchrl)
    assert int(direct["next", "truncated"].sum()) >= 10  # resets were crossed
    assert set(envs_info_keys(env_name)) <= set(direct["next"].keys())
    for key in collect.CARRIER_KEYS:
        assert torch.equal(d_carrier[key], t_carrier[key]), key
    assert torch.equal(d_rng, t_rng)  # the same draws: the rest of the run is the same too
    first, later = direct["action"][:100], direct["action"][100:]
    assert not torch.equal(first, later[:100])  # warm-up and policy both in the window


def envs_info_keys(env_name: str) -> list[str]:
    return list(make_cfg(f"env={env_name}").env.get("info_keys") or {})


def test_terminations_and_infos_on_the_three_leg_ant():
    """Ant falls (terminated, not truncated) and the 3-leg env's info column is read.

    Whether an untrained policy's ant falls below Ant's own 0.2 m within 600 frames depends
    on the float path of the host (it did on AMD EPYC, not on an Intel Xeon). A 0.5 m floor
    makes the falls certain on any host: a three-legged ant that nothing holds up sinks
    below 0.5 m within about 60 steps of a reset (zero action: 20-60 steps)."""
    sink = ("offpolicy.init_random_frames=0", "+env.kwargs.healthy_z_range=[0.5,1.0]")
    direct, *_ = batches("sac", "ant_3leg", True, *sink)
    torchrl, *_ = batches("sac", "ant_3leg", False, *sink)
    assert_same_batches(direct, torchrl)
    terminated, truncated = direct["next", "terminated"], direct["next", "truncated"]
    assert int(terminated.sum()) >= 3  # several falls, each followed by a reset
    assert not (terminated & truncated).any()
    assert (direct["next", "working_legs"] == 3).all()


def test_a_checkpoint_carrier_crosses_between_the_collectors():
    """A carrier saved mid-episode by either collector resumes in the other: with the env's
    state and the RNG restored, the next batches are the uninterrupted run's."""
    policy_only = "offpolicy.init_random_frames=0"
    whole, *_ = batches("td3", "ant", False, policy_only, n=BATCHES + 4)
    cut = BATCHES * 50
    for first_direct in (False, True):
        head, carrier, rng, first = batches("td3", "ant", first_direct, policy_only)
        assert int(carrier["step_count"]) > 0  # mid-episode
        snapshot = envs.capture(first.env)
        cfg, env, policy = pair("td3", "ant", policy_only)
        second = new_collector(cfg, env, policy, not first_direct)
        envs.restore(env, snapshot)
        load_carrier(second, carrier)
        torch.set_rng_state(rng)
        source = iter(second)
        tail = torch.cat([next(source) for _ in range(4)])
        assert_same_batches(head, whole[:cut])
        assert_same_batches(tail, whole[cut:])


def test_other_pairs_keep_torchrl_collector():
    """A TorchRL actor (torchrl_sac) and a ParallelEnv of workers go through TorchRL."""
    cfg, env, policy = pair("torchrl_sac", "reacher")
    assert not collect.collects_directly(env, policy)
    assert isinstance(collect.make_collector(cfg, env, policy, "cpu", 0), Collector)
    cfg, _, native = pair("sac", "reacher")
    workers = envs.make_train_env(cfg.env, seed=5, workers=2)
    try:
        assert not collect.collects_directly(workers, native)
    finally:
        workers.close()
