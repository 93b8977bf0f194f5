"""``eval_overlap=process`` (or ``true``) and ``eval_overlap=thread``: the evaluation runs
in a child process or a thread beside training and gives the in-process evaluation's numbers
(rows, ``best.pt``, videos, a leg switch, a seed group); a resume and a kill -9 keep them; a
failure in the child stops the run with its traceback."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
import torch
from tensordict.nn import TensorDictModule

from sacrl import checkpoint as ckpt
from sacrl.errors import ConfigError
from sacrl.loops.common import Counters
from sacrl.loops.eval_process import EvalProcess, EvalProcessError, EvalSpec
from sacrl.loops.eval_thread import EvalThread
from sacrl.run import train
from sacrl.schema import validate
from tests.conftest import TINY, make_cfg
from tests.helpers import (
    algo_state,
    assert_resumes_as_uninterrupted,
    leaves,
    rows,
    sacrl_until_checkpoint,
    without_final_eval,
)

SHORT_ANT = ["env.max_episode_steps=100", "eval_episodes=1"]
CASES = {
    "reacher": [],
    "ant-leg-switch": ["env=ant_3leg", "env.disable_at.frames=200", *SHORT_ANT],
    "td3": ["algo=td3"],
    "torchrl-sac": ["algo=torchrl_sac"],  # a TorchRL actor, evaluated through env.rollout
}


MODES = ["true", "thread"]  # the child process (true = process) and a thread


def both(tmp_path: Path, *overrides: str, mode: str = "true") -> tuple[Path, Path]:
    """The same run with the evaluation in the loop and overlapped (``mode``)."""
    inline, child = tmp_path / "inline", tmp_path / "child"
    train(make_cfg(*overrides, "eval_overlap=false"), inline)
    train(make_cfg(*overrides, f"eval_overlap={mode}"), child)
    return inline, child


def assert_same_run(inline: Path, child: Path) -> None:
    assert rows(child) == rows(inline)  # every row but wall_s, to the last digit
    a, b = algo_state(child), algo_state(inline)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    best_a, best_b = (ckpt.load(d / "ckpt" / ckpt.BEST) for d in (child, inline))
    assert {k: v for k, v in best_a.items() if k not in ("algo", "wall_s")} == {
        k: v for k, v in best_b.items() if k not in ("algo", "wall_s")
    }
    la, lb = dict(leaves(best_a["algo"])), dict(leaves(best_b["algo"]))
    assert la.keys() == lb.keys() and all(torch.equal(la[k], lb[k]) for k in la)
    last_a, last_b = (ckpt.load(d / "ckpt" / ckpt.LAST) for d in (child, inline))
    assert last_a["best_return"] == last_b["best_return"] > -float("inf")


# the TorchRL actor's case (about 20 s) runs with the slow tests
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    "case", [pytest.param(c, marks=pytest.mark.slow) if c == "torchrl-sac" else c for c in CASES]
)
def test_the_overlapped_evaluation_gives_the_in_process_numbers(case, mode, tmp_path):
    inline, child = both(tmp_path, *CASES[case], mode=mode)
    assert_same_run(inline, child)
    evals = [r for r in rows(child) if r["eval/return_mean"]]
    assert len(evals) >= 2
    if case == "ant-leg-switch":  # the evaluations right before and right after the switch
        at_switch = [r["eval/working_legs"] for r in evals if r["frames"] == "200"]
        assert [float(x) for x in at_switch] == [4.0, 3.0]


@pytest.mark.parametrize("mode", MODES)
def test_a_seed_group_evaluates_every_seed_overlapped(mode, tmp_path):
    inline, child = both(tmp_path, "seeds_per_process=2", "seed=5", mode=mode)
    for seed in ("seed5", "seed6"):
        assert_same_run(inline / seed, child / seed)


@pytest.mark.parametrize("mode", MODES)
def test_rows_between_evaluations_keep_their_order(mode, tmp_path):
    """Rows logged while an evaluation is out wait for it: frames never go backwards."""
    inline, child = both(tmp_path, "log_every=50", "eval_every=100", "total_frames=400", mode=mode)
    frames = [int(r["frames"]) for r in rows(child)]
    assert frames == sorted(frames) == list(range(50, 401, 50))
    assert rows(child) == rows(inline)


@pytest.mark.parametrize("mode", MODES)
def test_videos_are_recorded_by_the_overlapped_evaluation(mode, tmp_path):
    inline, child = both(tmp_path, "eval_video=true", "video_size=[96,64]", mode=mode)
    made = sorted(p.name for p in (child / "videos").glob("*.mp4"))
    assert made == sorted(p.name for p in (inline / "videos").glob("*.mp4"))
    assert made == ["eval_000000150.mp4", "eval_000000300.mp4"]
    for name in made:
        assert (child / "videos" / name).stat().st_size > 1000


@pytest.mark.parametrize("mode", MODES)
def test_a_resume_may_switch_the_overlap_and_continues_exactly(mode, tmp_path):
    whole, split = tmp_path / "whole", tmp_path / "split"
    common = ["offpolicy.frames_per_batch=25"]
    train(make_cfg(*common, "total_frames=350"), whole)
    train(make_cfg(*common, "total_frames=175", f"eval_overlap={mode}"), split)
    train(make_cfg(*common, "total_frames=350", f"resume={split}"), split)
    assert without_final_eval(rows(split), 175) == rows(whole)
    assert torch.equal(
        torch.cat([t.flatten() for t in algo_state(split).values()]),
        torch.cat([t.flatten() for t in algo_state(whole).values()]),
    )


def spawned_children(pid: int) -> list[int]:
    """The multiprocessing children (spawn) of process ``pid``."""
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
            if b"multiprocessing" in cmdline:
                found.append(int(child))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split()[2]
    except FileNotFoundError:
        return False
    return state != "Z"


@pytest.mark.slow  # about 40-50 s; CI runs it with the slow tests
@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads /proc")
def test_a_kill_9_takes_the_evaluation_process_along_and_the_run_resumes_exactly(tmp_path):
    run, whole = tmp_path / "run", tmp_path / "whole"
    args = [*TINY, "eval_overlap=true", "total_frames=30000", f"hydra.run.dir={run}"]
    proc = sacrl_until_checkpoint(args, run, tmp_path)
    children = spawned_children(proc.pid)
    assert children, "no evaluation process"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 20
    while any(alive(c) for c in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(alive(c) for c in children), "the evaluation process outlived its run"
    assert_resumes_as_uninterrupted(run, make_cfg("total_frames=900"), whole, tmp_path)


class _Stub:
    """An algorithm as the evaluator sees one: a policy and a state."""

    policy = TensorDictModule(torch.nn.Linear(10, 2), ["observation"], ["action"])  # Reacher

    def state_dict(self) -> dict:
        return {}


def spec_for(tmp_path: Path, **env) -> EvalSpec:
    env_cfg = {**dict(make_cfg().env), **env}
    return EvalSpec(env_cfg, 10_000, 1, {}, str(tmp_path / "ckpt"))


def test_an_evaluation_process_that_cannot_start_raises_its_traceback(tmp_path):
    process = EvalProcess(spec_for(tmp_path, id="sacrl/NoSuchEnv-v0"), sink=None)
    try:
        with pytest.raises(EvalProcessError, match="NoSuchEnv"):
            process.start(_Stub(), Counters(frames=150)).result()
    finally:
        process.close()


def test_a_dead_evaluation_process_stops_the_run_with_a_message(tmp_path):
    process = EvalProcess(spec_for(tmp_path), sink=None)
    try:
        process.proc.kill()
        process.proc.join()
        with pytest.raises(EvalProcessError, match="evaluation process"):
            process.start(_Stub(), Counters(frames=150)).result()
    finally:
        process.close()


def test_a_ctrl_c_while_the_evaluation_process_starts_leaves_it_working(tmp_path):
    """Ctrl-C goes to the whole process group: the child, still importing, must not die of it
    (the run stops through its own handler, then drains the child's evaluations)."""
    process = EvalProcess(spec_for(tmp_path), sink=None)  # Reacher, the default env
    try:
        os.kill(process.proc.pid, signal.SIGINT)
        time.sleep(0.5)
        os.kill(process.proc.pid, signal.SIGINT)
        stats = process.start(_Stub(), Counters(frames=150)).result()
        assert stats["eval/length_mean"] == 50  # one Reacher episode
        assert process.proc.is_alive()
    finally:
        process.close()


@pytest.mark.parametrize("mode", MODES)
def test_es_refuses_the_overlapped_evaluation_naming_the_key(mode):
    es = ["algo=es", "algo.population=6", "algo.eval_every_generations=2", "total_frames=600"]
    validate(make_cfg(*es))
    with pytest.raises(ConfigError, match="eval_overlap"):
        validate(make_cfg(*es, f"eval_overlap={mode}"))


def test_a_misspelt_overlap_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match="eval_overlap"):
        validate(make_cfg("eval_overlap=threads"))


def test_an_evaluation_thread_that_cannot_build_its_env_raises_at_the_result(tmp_path):
    evaluator = EvalThread(spec_for(tmp_path, id="sacrl/NoSuchEnv-v0"), sink=None)
    try:
        with pytest.raises(Exception, match="NoSuchEnv"):
            evaluator.start(_Stub(), Counters(frames=150)).result()
    finally:
        evaluator.close()


def test_the_evaluation_thread_runs_torch_on_one_thread_and_leaves_the_loops_count(tmp_path):
    """One OpenMP thread in the evaluation's thread (a second team of workers slowed the
    loop's update 2.7x after the first evaluation); the loop's own count is untouched."""
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    evaluator = EvalThread(spec_for(tmp_path), sink=None)
    try:
        stats = evaluator.start(_Stub(), Counters(frames=150)).result()
        assert stats["eval/length_mean"] == 50  # one Reacher episode
        assert evaluator.pool.submit(torch.get_num_threads).result() == 1
        assert torch.get_num_threads() == 2
    finally:
        evaluator.close()
        torch.set_num_threads(before)
