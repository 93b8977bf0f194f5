"""``runtime.eval_helper``: the evaluation shares its side-by-side episodes with a second
process. Every statistic and info key is the one-process evaluation's, bit for bit, whether
the helper steps its share, declines it, fails or is gone; a run's rows are the same with and
without it."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
import torch
from hydra.utils import instantiate

from sacrl.algos import SeedView
from sacrl.envs import make_env
from sacrl.evaluation import episodes, evaluate
from sacrl.evaluation import helper as helper_module
from sacrl.evaluation.helper import EpisodeHelper
from sacrl.run import train
from tests.conftest import make_cfg
from tests.helpers import rows


@pytest.fixture(scope="module")
def helper():
    helper = EpisodeHelper()
    deadline = time.monotonic() + 120
    while not helper.ready():  # the child imports torch and MuJoCo first
        assert time.monotonic() < deadline, "the helper process did not start"
        time.sleep(0.05)
    yield helper
    helper.close()


def policy_of(algo: str, env_name: str, *overrides: str):
    cfg = make_cfg(f"algo={algo}", f"env={env_name}", "env.max_episode_steps=80", *overrides)
    env = make_env(cfg.env, seed=3)
    torch.manual_seed(1)
    agent = instantiate(cfg.algo, _convert_="all")(env, device="cpu")
    return cfg, env, SeedView(agent, 0).policy


def shares(monkeypatch, helper) -> list:
    """What the helper gives back at each evaluation it was sent episodes for (None: it
    declined, and the loop stepped them)."""
    got, start, receive = [], helper.start, helper.receive
    sent = []

    def spy_start(*args):
        start(*args)  # which takes an answer owed from before: not this evaluation's
        sent.append(True)

    def spy_receive():
        answer = receive()
        if sent:
            sent.clear()
            got.append(answer)
        return answer

    monkeypatch.setattr(helper, "start", spy_start)
    monkeypatch.setattr(helper, "receive", spy_receive)
    return got


@pytest.mark.parametrize(
    "algo, env_name, overrides",
    [
        ("td3", "ant", []),
        ("sac", "ant_3leg", []),
        ("sac_v", "stairs", []),
        ("td3", "reacher", ["env.kwargs.tolerance=0.15"]),  # episodes of different lengths
    ],
)
def test_a_split_evaluation_is_the_one_process_evaluation_bit_for_bit(
    monkeypatch, helper, algo, env_name, overrides
):
    cfg, env, policy = policy_of(algo, env_name, *overrides)
    keys = cfg.env.get("info_keys")
    alone = evaluate(env, policy, episodes=5, seed=11, info_keys=keys)
    got = shares(monkeypatch, helper)
    split = evaluate(env, policy, episodes=5, seed=11, info_keys=keys, helper=helper)
    assert len(got) == 1 and got[0] is not None and len(got[0]) == 2  # it stepped 2 of 5
    assert split == alone  # every statistic and info key
    assert alone["eval/return_std"] > 0
    if env_name == "reacher":
        assert 1 < alone["eval/length_mean"] < 80  # some ended early, some ran out


def test_the_helper_follows_the_env_to_another_one(monkeypatch, helper):
    """Its env copies are made from the spec it is sent: a 3-leg env after a 4-leg one."""
    for env_name in ("ant", "ant_3leg", "ant"):
        cfg, env, policy = policy_of("td3", env_name)
        alone = evaluate(env, policy, episodes=4, seed=2)
        assert evaluate(env, policy, episodes=4, seed=2, helper=helper) == alone


def test_a_helper_whose_actions_differ_gives_its_episodes_back(monkeypatch, helper):
    """The child checks its actions on the start observations against the loop's: where
    they differ it steps nothing, and the loop steps those episodes itself."""
    cfg, env, policy = policy_of("td3", "ant")
    alone = evaluate(env, policy, episodes=4, seed=5)
    start = helper.start

    def off(spec, act, snapshots, obs, first, keys):
        return start(spec, act, snapshots, obs, first + 1e-6, keys)

    monkeypatch.setattr(helper, "start", off)
    got = shares(monkeypatch, helper)
    assert evaluate(env, policy, episodes=4, seed=5, helper=helper) == alone
    assert got == [None] and not helper.gone  # declined, not dropped


def test_an_answer_never_taken_does_not_reach_the_next_evaluation(monkeypatch, helper):
    """An evaluation that raised after sending its share leaves the child's answer in the
    pipe; the next evaluation gets its own episodes, not those."""
    cfg, env, policy = policy_of("td3", "ant")
    _, other, _ = policy_of("td3", "ant_3leg")

    def fail(*args):
        raise RuntimeError("raised mid-evaluation")

    with monkeypatch.context() as m:  # the loop's own share of the episodes raises
        m.setattr(episodes, "step_side_by_side", fail)
        with pytest.raises(RuntimeError, match="raised mid-evaluation"):
            evaluate(other, policy, episodes=4, seed=9, helper=helper)
    assert helper.owed  # its answer is still on its way
    assert evaluate(env, policy, episodes=4, seed=5, helper=helper) == evaluate(
        env, policy, episodes=4, seed=5
    )


def test_a_helper_that_died_leaves_the_numbers_as_they_were(recwarn):
    """A helper killed between evaluations: the loop warns once, steps every episode, and
    the statistics do not change."""
    helper = EpisodeHelper()
    try:
        while not helper.ready():
            time.sleep(0.05)
        cfg, env, policy = policy_of("sac", "ant")
        alone = evaluate(env, policy, episodes=4, seed=5)
        helper.proc.kill()
        helper.proc.wait()
        assert evaluate(env, policy, episodes=4, seed=5, helper=helper) == alone
        assert helper.gone and not helper.ready()
        assert evaluate(env, policy, episodes=4, seed=5, helper=helper) == alone
        dropped = [w for w in recwarn.list if "eval_helper" in str(w.message)]
        assert len(dropped) == 1
    finally:
        helper.close()


def test_a_helper_not_ready_yet_is_not_waited_for():
    """Right after its start the child is still importing: the evaluation does not wait."""
    helper = EpisodeHelper()
    try:
        cfg, env, policy = policy_of("td3", "reacher")
        if helper.ready():
            pytest.skip("the child was ready at once")
        assert evaluate(env, policy, episodes=3, seed=1, helper=helper) == evaluate(
            env, policy, episodes=3, seed=1
        )
    finally:
        helper.close()


def test_a_run_writes_the_same_rows_with_and_without_the_helper(tmp_path, monkeypatch):
    """A whole run (evaluations at 150 and 300 frames): every row the same, and the helper
    (started ready here: a run does not wait for its child) took its share of each."""
    common = ["algo=td3", "env=ant", "env.max_episode_steps=60", "eval.episodes=4"]
    train(make_cfg(*common, "runtime.eval_helper=false"), tmp_path / "one")
    ready = EpisodeHelper()
    while not ready.ready():
        time.sleep(0.05)
    monkeypatch.setattr(helper_module, "EpisodeHelper", lambda: ready)
    got = shares(monkeypatch, ready)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # the helper was never dropped
        train(make_cfg(*common, "runtime.eval_helper=true"), tmp_path / "two")
    assert rows(tmp_path / "two") == rows(tmp_path / "one")
    assert len(got) == 2 and all(len(share) == 2 for share in got)  # 2 of 4 episodes each
    assert ready.proc.poll() is not None  # the run closed it


def test_a_seed_group_shares_one_helper(tmp_path, monkeypatch):
    """runtime.seeds_per_process=2: one helper for both seeds' evaluations, each seed's rows
    as without it."""
    common = ["algo=td3", "env=ant", "env.max_episode_steps=60", "eval.episodes=4",
              "runtime.seeds_per_process=2"]  # fmt: skip
    train(make_cfg(*common, "runtime.eval_helper=false"), tmp_path / "one")
    ready, made = EpisodeHelper(), []
    while not ready.ready():
        time.sleep(0.05)
    monkeypatch.setattr(helper_module, "EpisodeHelper", lambda: made.append(1) or ready)
    got = shares(monkeypatch, ready)
    train(make_cfg(*common, "runtime.eval_helper=true"), tmp_path / "two")
    for seed in ("seed0", "seed1"):
        assert rows(tmp_path / "two" / seed) == rows(tmp_path / "one" / seed)
    assert made == [1]  # made once, by the first seed's evaluator
    assert ready.proc.poll() is not None  # the last evaluator closed it
    assert len(got) == 4 and all(got)  # 2 evaluations of each seed, each shared


@pytest.mark.parametrize(
    "env_name, setting, threads, episodes, wanted",
    [
        ("ant", "auto", 1, 10, False),  # one core: it would share it
        ("ant", "auto", 2, 10, True),  # 10 x 1000 steps
        ("stairs", "auto", 2, 10, True),
        ("reacher", "auto", 2, 10, False),  # 10 x 50 steps: 0.05 s
        ("reacher", True, 1, 10, True),
        ("ant", False, 2, 10, False),
        ("ant", True, 2, 1, False),  # nothing to share
    ],
)
def test_when_an_evaluation_uses_the_helper(env_name, setting, threads, episodes, wanted):
    env = make_env(make_cfg(f"env={env_name}", tiny=False).env, seed=0)
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(threads)
        assert helper_module.wanted(setting, env, episodes) == wanted
    finally:
        torch.set_num_threads(before)
        env.close()


def test_a_run_that_never_evaluates_starts_no_helper(tmp_path, monkeypatch):
    def refuse():
        raise AssertionError("a helper was started")

    monkeypatch.setattr(helper_module, "EpisodeHelper", refuse)
    cfg = make_cfg("env=ant", "env.max_episode_steps=60", "eval.every=0",
                   "runtime.eval_helper=true")  # fmt: skip
    assert train(cfg, tmp_path / "run")["status"] == "done"


SCRIPT = """
import os, sys
from hydra import compose, initialize_config_dir
from sacrl.app import config_dir
from sacrl.run import train

with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
    cfg = compose("config", overrides=sys.argv[1:])
train(cfg, os.path.join("runs", str(os.getpid())))  # no __main__ guard
print("trained", flush=True)
"""


def test_a_script_without_a_main_guard_trains_once(tmp_path):
    """The helper is not a multiprocessing child, which would import the run's script again:
    a script that trains at import (no ``if __name__ == "__main__":``) trains once, and the
    helper did not fail."""
    (tmp_path / "script.py").write_text(SCRIPT)
    tiny = ["total_frames=1500", "offpolicy.init_random_frames=100", "eval.every=500",
            "offpolicy.batch_size=32", "algo.hidden_sizes=[32,32]", "runtime.threads=1",
            "eval.episodes=2", "progress=false", "algo=td3", "env=reacher",
            "runtime.eval_helper=true"]  # fmt: skip
    out = subprocess.run([sys.executable, "script.py", *tiny], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.count("trained") == 1
    assert len(list((tmp_path / "runs").iterdir())) == 1  # one run, no second one
    assert "eval_helper" not in out.stderr  # the helper was not dropped


def helpers_of(pid: int) -> list[int]:
    """The pids of the evaluation helpers whose parent is ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == pid and any(b"sacrl.evaluation.helper" in part for part in cmdline):
            found.append(int(entry.name))
    return found


def gone(pid: int, seconds: float = 20.0) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if not Path(f"/proc/{pid}").exists() or "Z" in _state(pid):
            return True
        time.sleep(0.05)
    return False


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
@pytest.mark.parametrize("how", ["kill -9", "SIGTERM"])
def test_a_stopped_run_leaves_no_helper_behind(tmp_path, how):
    """A run killed with -9 takes its helper along (an idle helper sees its pipe close; a
    busy one gets PR_SET_PDEATHSIG's SIGKILL); one stopped with SIGTERM closes it on its way
    out."""
    run_dir = tmp_path / "run"
    args = ["algo=td3", "env=reacher", "total_frames=200000", "offpolicy.init_random_frames=100",
            "offpolicy.batch_size=32", "algo.hidden_sizes=[32,32]", "runtime.threads=1",
            "runtime.eval_helper=true", "progress=false", f"hydra.run.dir={run_dir}"]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "sacrl", *args], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        deadline, found = time.monotonic() + 120, []
        while not found and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
            found = helpers_of(proc.pid)
        assert found, "the run started no helper"
        proc.send_signal(signal.SIGKILL if how == "kill -9" else signal.SIGTERM)
        proc.wait(timeout=120)
        assert gone(found[0]), f"the helper {found[0]} outlived its run ({how})"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
