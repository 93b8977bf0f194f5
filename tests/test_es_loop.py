"""algo=es end to end: lockstep rollouts equal member-by-member ones, runs reproduce, resume
continues the same generations, backends and worker counts agree, bad settings are named."""

from __future__ import annotations

import csv
import json

import gymnasium as gym
import numpy as np
import pytest
import torch

from sacrl import checkpoint as ckpt
from sacrl.algos.es import ES, normalise, policy_spec
from sacrl.envs import make_env
from sacrl.errors import ConfigError
from sacrl.loops.evolution import opened_run
from sacrl.loops.evolution.population import InProcess, ProcessPool, SliceWorker, make_gym_env
from sacrl.run import train
from sacrl.schema import validate
from tests.conftest import make_cfg

ES_TINY = [
    "algo=es",
    "algo.population=6",
    "algo.hidden_sizes=[8,8]",
    "eval.every=300",  # after every generation of Reacher (6 members x 50 frames)
    "algo.workers=1",
    "eval.episodes=1",
    "total_frames=600",
    "ckpt_every=0",
]


def rows(run_dir):
    with open(run_dir / "metrics.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


def theta(run_dir):
    return ckpt.load(run_dir / "ckpt" / ckpt.LAST)["algo"]["theta"]


def _ant_es(sigma=0.5):
    cfg = make_cfg(*ES_TINY, "env=ant", "env.max_episode_steps=60")
    spec = policy_spec(make_env(cfg.env, seed=0), (8, 8), "tanh")
    return cfg, ES(spec, population=6, sigma=sigma, seed=1)


def sequential_return(env_cfg, spec, gen, i, infos=None):
    """Member i alone through the wrapped gymnasium env: the reference for the lockstep path.
    Appends each step's info to ``infos`` when given."""
    env = make_gym_env(env_cfg)
    obs, _ = env.reset(seed=gen.env_seed(i))
    layers, total, steps = spec.layers(gen.params(i)[None]), 0.0, 0
    for _ in range(env_cfg["max_episode_steps"]):
        act = spec.act(layers, normalise(obs[None], gen.obs_mean, gen.obs_std))[0]
        obs, reward, terminated, truncated, info = env.step(act)
        total, steps = total + reward, steps + 1
        if infos is not None:
            infos.append(info)
        if terminated or truncated:
            break
    return total, steps


def test_lockstep_batches_equal_member_by_member_rollouts():
    """Members that end early (unhealthy ants) are masked; every return, length and obs sum
    matches a sequential rollout, whatever the batch size."""
    cfg, es = _ant_es()
    env_cfg = dict(cfg.env, kwargs={"healthy_z_range": [0.5, 1.0]}, max_episode_steps=60)
    gen = es.ask()
    full = InProcess(env_cfg, es.spec).evaluate(gen)
    in_twos = SliceWorker(env_cfg, es.spec, batch_size=2).run(gen, range(6))
    for key in ("returns", "lengths", "obs_sum"):
        np.testing.assert_array_equal(getattr(full, key), getattr(in_twos, key))
    for i in range(6):
        ret, steps = sequential_return(env_cfg, es.spec, gen, i)
        assert full.lengths[i] == steps and full.returns[i] == pytest.approx(ret, rel=1e-12)
    assert full.lengths.min() < 60 == full.lengths.max()  # some ended early, some ran out


def test_worker_processes_give_the_same_result_as_one_worker():
    cfg, es = _ant_es()
    gen = es.ask()
    one = InProcess(dict(cfg.env), es.spec).evaluate(gen)
    pool = ProcessPool(dict(cfg.env), es.spec, workers=2)
    try:
        two = pool.evaluate(gen)
    finally:
        pool.close()
    for key in ("returns", "lengths", "obs_sum", "obs_sumsq"):
        np.testing.assert_array_equal(getattr(one, key), getattr(two, key))


def test_tiny_run_logs_generations_and_evaluations(tmp_path):
    summary = train(make_cfg(*ES_TINY, "env=reacher"), tmp_path)
    table = rows(tmp_path)
    assert summary["status"] == "done" and summary["frames"] == 600  # 2 generations of 6 x 50
    assert [int(r["frames"]) for r in table] == [300, 600]
    assert [int(r["generation"]) for r in table] == [1, 2]
    last = table[-1]
    for col in ("train/fitness_mean", "train/fitness_max", "train/fitness_std", "train/sigma"):
        assert last[col]
    assert float(last["train/update_norm"]) > 0 and float(last["train/sigma"]) == 0.02
    assert last["eval/return_mean"] and float(last["eval/length_mean"]) == 50
    assert (tmp_path / "ckpt" / ckpt.BEST).exists()


def test_same_seed_gives_identical_generations(tmp_path):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    train(make_cfg(*ES_TINY, "env=reacher", "seed=5"), a)
    train(make_cfg(*ES_TINY, "env=reacher", "seed=5", "algo.workers=2"), b)
    train(make_cfg(*ES_TINY, "env=reacher", "seed=6"), c)
    assert rows(a) == rows(b)
    assert torch.equal(theta(a), theta(b))
    assert rows(a) != rows(c)


def test_resume_continues_the_same_generations(tmp_path):
    """3 generations + resume + 2 == 5 generations; a row logged after the last checkpoint
    (as a crash would leave it) is dropped on resume. Ant episodes end at different steps."""
    common = [*ES_TINY, "env=ant", "env.max_episode_steps=30", "algo.sigma=0.3"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    train(make_cfg(*common, "total_frames=800"), whole)
    train(make_cfg(*common, "total_frames=400"), split)
    frames = ckpt.load(split / "ckpt" / ckpt.LAST)["counters"]["frames"]
    with open(split / "metrics.csv", "a") as f:
        f.write(f"{frames + 1},0,0,0.0\n")
    train(make_cfg(*common, "total_frames=800", f"resume={split}"), split)
    assert rows(split) == rows(whole) and len(rows(whole)) >= 4
    assert torch.equal(theta(split), theta(whole))


def test_a_resume_may_spread_the_population_over_more_workers(tmp_path):
    """ES's generations do not depend on the worker count, so a resume may change it (to use
    the cores a finished run beside it left idle) and still continue the same run."""
    common = [*ES_TINY, "env=ant", "env.max_episode_steps=30", "algo.sigma=0.3"]
    whole, split = tmp_path / "whole", tmp_path / "split"
    train(make_cfg(*common, "total_frames=800"), whole)
    train(make_cfg(*common, "total_frames=400"), split)
    train(make_cfg(*common, "total_frames=800", "algo.workers=2", f"resume={split}"), split)
    assert rows(split) == rows(whole) and torch.equal(theta(split), theta(whole))
    (entry,) = [json.loads(line) for line in (split / "resumes.jsonl").read_text().splitlines()]
    assert entry["changed"] == {"algo.workers": [1, 2], "total_frames": [400, 800]}


def test_a_resume_may_not_change_the_population(tmp_path):
    train(make_cfg(*ES_TINY, "env=reacher"), tmp_path)
    bad = make_cfg(*ES_TINY, "env=reacher", "algo.population=8", f"resume={tmp_path}")
    with pytest.raises(ConfigError, match=r"^algo.population=8 is invalid on resume.*workers"):
        train(bad, tmp_path)


def test_stop_request_checkpoints_and_reports_interrupted(tmp_path):
    with opened_run(make_cfg(*ES_TINY, "env=reacher"), tmp_path) as loop:
        loop.stop_requested = lambda: True
        assert loop.run() == "interrupted"
    assert ckpt.load(tmp_path / "ckpt" / ckpt.LAST)["counters"]["updates"] == 1


@pytest.mark.parametrize(
    "override,named",
    [
        ("algo.population=7", "algo.population=7"),
        ("algo.sigma=0", "algo.sigma=0"),
        ("algo.sigma=-0.1", "algo.sigma=-0.1"),
        ("algo.workers=8", "algo.workers=8"),
        ("algo.backend=mpi", "algo.backend='mpi'"),
        ("algo.fitness=rank", "algo.fitness='rank'"),
        ("algo.sigma_decay=1.5", "algo.sigma_decay=1.5"),
    ],
)
def test_bad_es_value_is_named(override, named):
    with pytest.raises(ConfigError) as err:
        validate(make_cfg(*ES_TINY, override))
    assert named in str(err.value)


def test_odd_population_is_fine_without_mirroring():
    validate(make_cfg(*ES_TINY, "algo.population=7", "algo.mirrored=false"))


@pytest.mark.slow
def test_ray_backend_gives_the_same_generations_as_local(tmp_path):
    ray = pytest.importorskip("ray")
    local, remote = tmp_path / "local", tmp_path / "ray"
    common = [*ES_TINY, "env=ant", "env.max_episode_steps=30", "total_frames=500"]
    train(make_cfg(*common), local)
    try:
        train(make_cfg(*common, "algo.backend=ray", "algo.workers=2"), remote)
    finally:
        ray.shutdown()
    assert rows(local) == rows(remote)
    assert torch.equal(theta(local), theta(remote))


def test_gym_registry_has_every_env_the_es_path_uses():
    for name in ("reacher", "ant", "ant_3leg", "stairs", "drake_reach"):
        assert make_cfg(f"env={name}").env.id in gym.registry


def test_reacher_batched_steps_equal_member_by_member_rollouts():
    """Reacher steps a whole batch in one ``step_many`` call; with a tolerance wide enough
    that some members terminate early, every return, length and obs sum is still that of a
    member-by-member rollout through the wrapped gymnasium env, and so are the per-episode
    info reductions."""
    cfg = make_cfg(*ES_TINY, "env=reacher")
    env_cfg = dict(
        cfg.env,
        kwargs={"tolerance": 0.12},
        max_episode_steps=50,
        info_keys={"distance": "min", "reward_ctrl": "last"},
    )
    spec = policy_spec(make_env(cfg.env, seed=0), (8, 8), "tanh")
    es = ES(spec, population=6, sigma=2.0, seed=4)
    gen = es.ask()
    full = SliceWorker(env_cfg, es.spec, batch_size=None).run(gen, range(6))
    for i in range(6):
        infos = []
        ret, steps = sequential_return(env_cfg, es.spec, gen, i, infos)
        assert full.lengths[i] == steps and full.returns[i] == pytest.approx(ret, rel=1e-12)
        assert full.infos["distance"][i] == min(info["distance"] for info in infos)
        assert full.infos["reward_ctrl"][i] == infos[-1]["reward_ctrl"]
    assert full.lengths.min() < 50 == full.lengths.max()  # some ended early, some ran out


def test_batched_step_only_where_it_defines_the_step_in_use():
    from sacrl.envs.ant import AntLegsEnv
    from sacrl.envs.reacher import ToleranceReacherEnv
    from sacrl.loops.evolution.population import batched_step

    class OwnStep(AntLegsEnv):
        def step(self, action):
            return super().step(action)

    class SameStep(AntLegsEnv):
        pass

    from sacrl.envs.stairs import AntStairsEnv

    assert batched_step(ToleranceReacherEnv) is ToleranceReacherEnv.step_many
    assert batched_step(AntStairsEnv) is AntStairsEnv.step_many
    assert batched_step(SameStep) is AntLegsEnv.step_many
    assert batched_step(OwnStep) is None
    assert batched_step(gym.envs.mujoco.ant_v5.AntEnv) is None
