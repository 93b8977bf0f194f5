"""``offpolicy.collect_overlap=true``: each batch acts with the policy of one batch of updates
earlier and draws its noise from the collector's own generator, so the next batch is
collected in a thread while the updates run. Runs stay deterministic and resume exactly
(after a stop with a batch collected ahead, and after a kill -9); off, nothing changes."""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import pytest
import torch
from tensordict.nn import InteractionType
from tensordict.nn import interaction_type as exploration_type
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl import checkpoint as ckpt
from sacrl.algos.policies import acting_weights
from sacrl.errors import ConfigError
from sacrl.loops.offpolicy import opened_run
from sacrl.run import train
from sacrl.schema import validate
from tests.conftest import TINY, make_cfg
from tests.helpers import (
    algo_state,
    assert_resumes_as_uninterrupted,
    rows,
    sacrl_until_checkpoint,
)

LAG = ["offpolicy.collect_overlap=true", "ckpt_every=0", "eval_every=100"]


def same_params(a: Path, b: Path) -> bool:
    sa, sb = algo_state(a), algo_state(b)
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_two_lagged_runs_with_one_seed_are_identical(algo, tmp_path):
    a, b, plain = tmp_path / "a", tmp_path / "b", tmp_path / "plain"
    train(make_cfg(f"algo={algo}", *LAG), a)
    train(make_cfg(f"algo={algo}", *LAG), b)
    assert rows(a) == rows(b) and same_params(a, b)
    train(make_cfg(f"algo={algo}", "ckpt_every=0", "eval_every=100"), plain)
    assert rows(plain) != rows(a)  # the lag and the collector's own noise change what is learned


def test_each_batch_acts_with_the_policy_of_one_batch_of_updates_earlier(tmp_path):
    cfg = make_cfg(*LAG, "total_frames=400")
    synced, used, threads = [], [], set()
    with opened_run(cfg, tmp_path) as loop:
        lane = loop.lanes[0]
        live = lane.algo.policy
        sync = lane.sync_acting

        def recorded_sync():  # the trained weights at each sync: before that round of updates
            synced.append([t.clone() for t in acting_weights(live)])
            sync()

        lane.sync_acting = recorded_sync
        member = lane.acting.module.net
        forward = member.forward

        def recorded_forward(obs):
            used.append((len(synced) - 1, [t.clone() for t in acting_weights(lane.acting)]))
            threads.add(threading.current_thread().name)
            return forward(obs)

        member.forward = recorded_forward
        assert loop.run() == "done"
    assert used and any(name.startswith("sacrl-collect") for name in threads)
    learning = 0
    for index, weights in used:
        assert all(torch.equal(w, s) for w, s in zip(weights, synced[index], strict=True))
        later = synced[index + 1 : index + 2]  # the trained weights after that round of updates
        if later and not all(torch.equal(a, b) for a, b in zip(synced[index], *later, strict=True)):
            learning += 1  # weights one round of updates older than the trained ones
    assert learning == 300  # every policy step of the learning phase (frames 100-400)


def test_the_lagged_policy_acts_on_one_torch_thread_in_either_thread(tmp_path):
    """A run at two torch threads: every forward of the lagged policy, in the collecting
    thread and in the loop's (the warm-up, a batch not collected ahead), runs on one torch
    thread (at the loop's count the collecting thread started a second team of OpenMP
    workers, and the run went at half the update's rate), and the loop keeps its two."""
    cfg = make_cfg(*LAG, "total_frames=400", "threads=2", "ckpt_every=200")
    counts, loop_counts = {}, []
    try:
        with opened_run(cfg, tmp_path) as loop:
            lane = loop.lanes[0]
            member = lane.acting.module.net
            forward, learn = member.forward, loop.learn

            def recorded_forward(obs):
                name = threading.current_thread().name.split("_")[0]
                counts.setdefault(name, set()).add(torch.get_num_threads())
                return forward(obs)

            def recorded_learn():
                loop_counts.append(torch.get_num_threads())
                learn()

            member.forward, loop.learn = recorded_forward, recorded_learn
            assert loop.run() == "done"
    finally:
        torch.set_num_threads(1)
    assert counts == {"sacrl-collect": {1}, "MainThread": {1}}  # a checkpoint: the loop's
    assert set(loop_counts) == {2}


def test_a_stop_with_a_batch_collected_ahead_resumes_exactly(tmp_path):
    whole, split = tmp_path / "whole", tmp_path / "split"
    common = [*LAG, "total_frames=400"]
    train(make_cfg(*common), whole)
    cfg = make_cfg(*common)
    with opened_run(cfg, split) as loop:
        lane, hooks, seen = loop.lanes[0], loop.lanes[0].hooks, {}

        def hooks_then_stop(before):  # a Ctrl-C while the next batch is being collected
            hooks(before)
            seen["stop"] = lane.counters.frames >= 250

        lane.hooks = hooks_then_stop
        loop.stop_requested = lambda: seen.get("stop", False)
        assert loop.run() == "interrupted"
    state = ckpt.load(split / "ckpt" / ckpt.LAST)
    assert state["counters"]["frames"] == 250 and state["pending"] is not None
    assert state["pending"].numel() == 50
    train(make_cfg(*common, f"resume={split}"), split)
    assert rows(split) == rows(whole)
    assert same_params(split, whole)


@pytest.mark.slow  # about 40-50 s; CI runs it with the slow tests
def test_a_lagged_run_killed_with_kill_9_resumes_exactly(tmp_path):
    run, whole = tmp_path / "run", tmp_path / "whole"
    common = ["offpolicy.collect_overlap=true", "eval_every=100"]
    args = [*TINY, *common, "total_frames=30000", f"hydra.run.dir={run}"]
    proc = sacrl_until_checkpoint(args, run, tmp_path)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert_resumes_as_uninterrupted(run, make_cfg(*common, "total_frames=900"), whole, tmp_path)


def test_the_collecting_threads_exploration_mode_stays_in_that_thread():
    """An evaluation in the loop's thread stays deterministic while the collector, in its
    thread, sets the random exploration mode (as TorchRL's collector does on every batch)."""
    inside, release, seen = threading.Event(), threading.Event(), {}

    def collect():
        with set_exploration_type(ExplorationType.RANDOM, thread_local=True):
            with set_exploration_type(ExplorationType.RANDOM):  # the collector's own context
                seen["thread"] = exploration_type()
                inside.set()
                release.wait(10)

    with set_exploration_type(ExplorationType.DETERMINISTIC):
        worker = threading.Thread(target=collect)
        worker.start()
        assert inside.wait(10)
        seen["main"] = exploration_type()
        release.set()
        worker.join()
    assert seen == {"thread": InteractionType.RANDOM, "main": InteractionType.DETERMINISTIC}


@pytest.mark.parametrize(
    "override", ["seeds_per_process=2", "algo=torchrl_sac"], ids=["seed-group", "torchrl"]
)
def test_the_lagged_collector_refuses_what_it_cannot_lag(override):
    with pytest.raises(ConfigError, match="offpolicy.collect_overlap"):
        validate(make_cfg("offpolicy.collect_overlap=true", override))
