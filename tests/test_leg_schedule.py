"""Issue 4's leg-disable schedule: the switch reaches the training env (in-process or in
ParallelEnv workers) and the evaluation env at once, with an evaluation right before and
right after it, and survives a resume."""

from __future__ import annotations

import re

import numpy as np
import pytest
from torchrl.envs.batched_envs import BatchedEnvBase

from sacrl import checkpoint as ckpt
from sacrl.errors import ConfigError
from sacrl.loops.offpolicy import opened_run
from sacrl.run import train
from sacrl.schema import validate
from tests.conftest import make_cfg, metrics_rows
from tests.helpers import without_final_eval

LEG1 = [2, 3]  # leg 1's actuators (hip_1, ankle_1) in Ant's actuator order
TIMING = {"wall_s"}
SHORT = ["env.max_episode_steps=100", "eval.episodes=1"]  # evaluation is most of a tiny run


def gears(env) -> list[np.ndarray]:
    """Each gymnasium env's actuator gears: one env, or one per ParallelEnv worker."""
    if isinstance(env, BatchedEnvBase):
        return [np.asarray(g)[:, 0] for g in env.unwrapped.model.actuator_gear()]
    return [env.unwrapped.model.actuator_gear[:, 0].copy()]


def assert_leg1(env, disabled: bool) -> None:
    for gear in gears(env):
        assert (gear[LEG1] == 0).all() == disabled
        assert (np.delete(gear, LEG1) > 0).all()


def switch_rows(table: list[dict]) -> tuple[dict, dict]:
    """The evaluation rows logged right before and right after the switch."""
    pairs = [
        (a, b)
        for a, b in zip(table, table[1:], strict=False)
        if a["working_legs"] == "4" and b["working_legs"] == "3"
    ]
    assert len(pairs) == 1, [r["working_legs"] for r in table]
    return pairs[0]


@pytest.mark.parametrize(
    "workers,at",
    [(1, 150), (1, 200), (2, 200)],  # 150: the regular evaluation is the "before" row
    ids=["in-process", "in-process-between-evals", "2-workers"],
)
def test_switch_at_frame_reaches_training_and_evaluation_envs(workers, at, tmp_path):
    cfg = make_cfg(
        "env=ant_3leg", f"env.disable_at.frames={at}", f"runtime.env_workers={workers}", *SHORT
    )
    with opened_run(cfg, tmp_path) as loop:
        assert_leg1(loop.lanes[0].train_env, disabled=False)
        assert_leg1(loop.lanes[0].evaluator.env, disabled=False)
        assert loop.run() == "done"
        assert len(gears(loop.lanes[0].train_env)) == workers
        assert_leg1(loop.lanes[0].train_env, disabled=True)
        assert_leg1(loop.lanes[0].evaluator.env, disabled=True)
    table = metrics_rows(tmp_path)
    before, after = switch_rows(table)
    assert before["frames"] == after["frames"] == str(at)
    assert float(before["eval/working_legs"]) == 4 and float(after["eval/working_legs"]) == 3
    assert before["eval/return_mean"] and after["eval/return_mean"]
    assert all(r["working_legs"] == "4" for r in table if int(r["frames"]) < at)
    assert all(r["working_legs"] == "3" for r in table if int(r["frames"]) > at)


def test_switch_by_episodes(tmp_path):
    """Report 001's experiment 2 at tiny scale: the switch after N training episodes."""
    cfg = make_cfg(
        "+experiment=ant_4leg_then_3leg",
        "env.disable_at.episodes=2",
        "env.max_episode_steps=60",
        "total_frames=250",
        "eval.episodes=1",
    )
    train(cfg, tmp_path)
    table = metrics_rows(tmp_path)
    before, after = switch_rows(table)
    assert int(before["episodes"]) >= 2 and before["frames"] == after["frames"]
    assert float(before["eval/working_legs"]) == 4 and float(after["eval/working_legs"]) == 3
    assert all(int(r["episodes"]) < 2 for r in table[: table.index(before)])
    state = ckpt.load(tmp_path / "ckpt" / ckpt.LAST)
    assert state["switches"] == [{"switched": True}]
    assert state["env"]["core"]["disabled_legs"] == (1,)


def test_resume_after_the_switch_keeps_the_leg_disabled(tmp_path):
    """A run stopped after the switch rebuilds its envs with four legs; loading the
    checkpoint disables leg 1 again in both, and the run continues exactly."""
    common = ["env=ant_3leg", "env.disable_at.frames=100", "offpolicy.frames_per_batch=25", *SHORT]
    whole, split = tmp_path / "whole", tmp_path / "split"
    train(make_cfg(*common, "total_frames=300"), whole)
    train(make_cfg(*common, "total_frames=175"), split)
    with opened_run(make_cfg(*common, "total_frames=300"), split) as loop:
        assert loop.counters.frames == 175
        assert_leg1(loop.lanes[0].train_env, disabled=True)
        assert_leg1(loop.lanes[0].evaluator.env, disabled=True)
        loop.run()
    strip = [{k: v for k, v in r.items() if k not in TIMING} for r in metrics_rows(split)]
    strip = without_final_eval(strip, 175)
    assert strip == [{k: v for k, v in r.items() if k not in TIMING} for r in metrics_rows(whole)]


@pytest.mark.parametrize(
    "experiment,legs",
    [("ant_4leg", "4"), ("ant_3leg_from_start", "3")],
)
def test_report_001_experiments_run_tiny(experiment, legs, tmp_path):
    train(make_cfg(f"+experiment={experiment}", "total_frames=150", *SHORT), tmp_path)
    table = metrics_rows(tmp_path)
    assert {r["working_legs"] for r in table} == {legs}
    assert {float(r["eval/working_legs"]) for r in table if r["eval/working_legs"]} == {float(legs)}


@pytest.mark.parametrize(
    "override,key",
    [
        ("runtime.env_workers=3", "offpolicy.frames_per_batch"),
        ("runtime.env_workers=0", "runtime.env_workers"),
        ("+env.disable_at={frames: 10, episodes: 2}", "env.disable_at"),
        ("env.disable_at.frames=-5", "env.disable_at.frames"),
        ("env.kwargs.disabled_legs=[7]", "env.kwargs.disabled_legs"),
    ],
)
def test_bad_schedule_or_workers_names_the_key(override, key):
    with pytest.raises(ConfigError, match=rf"^{re.escape(key)}[=: ]"):
        validate(make_cfg("env=ant_3leg", override))


def test_schedule_on_an_env_without_legs_fails_before_training(tmp_path):
    with pytest.raises(ConfigError, match=r"^env.disable_at=.*no legs to disable"):
        train(make_cfg("env=reacher", "+env.disable_at.frames=100"), tmp_path)
    assert not (tmp_path / "ckpt").exists()
