"""ES population evaluation throughput: env frames/s against raw physics and report 004's loop.

Three ways to spend the same machine, interleaved round by round, medians quoted:

- ``sacrl``: whole ES generations (ask, lockstep rollouts in one worker process per core,
  in batches of ``algo.lockstep_members``'s default, tell), the env frames they consumed per
  second of wall time;
- ``raw``: the same MuJoCo model stepped by ``mujoco.mj_step(model, data, nstep=frame_skip)``
  (one env step of physics, no Python env code) with random controls, in one worker process
  per core;
- ``raw_same``: the same, replaying the start states and controls of one of sacrl's own
  generations: physics cost depends on the states (Ant's contacts), and random controls
  visit other states than ES policies do, so this is the like-for-like ceiling;
- ``sequential``: report 004's ES loop, one member after another through the wrapped
  gymnasium env, one numpy forward per step, in one process (its code used one).

Also ``sacrl_1``: sacrl with a single worker, to separate what lockstep batching buys from what
the second core buys.

    python bench/es_throughput.py --repeats 3 --seconds 6
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import shlex
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

from sacrl.algos.es import ES, PolicySpec
from sacrl.loops.evolution.population import make_pool

RESULTS = Path(__file__).parent / "results"
# name: (env config as conf/env gives it, population, episode limit)
CASES = {
    "Ant": ({"id": "sacrl/AntLegs-v0", "kwargs": {}}, 64, 200),  # env=ant: Ant-v5, lean step
    "Reacher": ({"id": "sacrl/Reacher-v0", "kwargs": {}}, 256, 50),
}
HIDDEN = (40, 40)


def default_batch() -> int | None:
    """``algo.lockstep_members`` as conf/algo/es.yaml sets it (what a run steps together)."""
    from omegaconf import OmegaConf

    from sacrl.app import config_dir

    return OmegaConf.load(Path(config_dir()) / "algo" / "es.yaml").lockstep_members


def spec_for(env_cfg) -> PolicySpec:
    import sacrl.envs  # noqa: F401

    env = gym.make(env_cfg["id"], **env_cfg["kwargs"])
    space = env.action_space
    return PolicySpec(
        env.observation_space.shape[0],
        tuple(space.low.tolist()),
        tuple(space.high.tolist()),
        HIDDEN,
        "relu",  # report 004's network: 40-40 ReLU, tanh output
    )


def run_sacrl(env_cfg, population, limit, seconds, workers) -> float:
    env_cfg = {**env_cfg, "max_episode_steps": limit}
    es = ES(spec_for(env_cfg), population=population, sigma=0.02, seed=0)
    pool = make_pool(env_cfg, es.spec, "local", workers, default_batch())
    try:
        pool.evaluate(es.ask())  # warm-up: every worker builds its envs once per run
        frames, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            gen = es.ask()
            res = pool.evaluate(gen)
            n = int(res.lengths.sum())
            es.tell(gen, res.returns, res.obs_sum.sum(0), res.obs_sumsq.sum(0), n)
            frames += n
        return frames / (time.perf_counter() - start)
    finally:
        pool.close()


def _raw_worker(args) -> int:
    env_id, kwargs, deadline, limit = args
    import sacrl.envs  # noqa: F401

    env = gym.make(env_id, **kwargs).unwrapped
    model, data, skip = env.model, env.data, env.frame_skip
    rng = np.random.default_rng(os.getpid())
    low, high = model.actuator_ctrlrange.T
    steps = 0
    while time.time() < deadline:
        mujoco.mj_resetData(model, data)
        for _ in range(limit):
            data.ctrl[:] = rng.uniform(low, high)
            mujoco.mj_step(model, data, nstep=skip)
        steps += limit
    return steps


def on_every_core(worker, env_cfg, what, seconds, workers) -> float:
    """Steps per second of ``worker(env id, kwargs, deadline, what)`` in ``workers``
    processes at once."""
    ctx = mp.get_context("fork")
    with ctx.Pool(workers) as pool:
        start = time.time()
        args = (env_cfg["id"], env_cfg["kwargs"], start + seconds, what)
        steps = pool.map(worker, [args] * workers)
        return sum(steps) / (time.time() - start)


def run_raw(env_cfg, limit, seconds, workers) -> float:
    return on_every_core(_raw_worker, env_cfg, limit, seconds, workers)


def record_generation(env_cfg, population, limit) -> list[tuple]:
    """The trajectories of one ES generation as sacrl rolls them out: per episode its start
    state (qpos, qvel after reset) and the controls applied, recorded by wrapping each
    env's own reset and its step (or its class's ``step_many``, which the lockstep rollouts
    call instead where an env has one)."""
    from sacrl.loops.evolution.population import SliceWorker

    env_cfg = {**env_cfg, "max_episode_steps": limit}
    es = ES(spec_for(env_cfg), population=population, sigma=0.02, seed=0)
    worker = SliceWorker(env_cfg, es.spec, None)
    worker._envs(population)
    episodes, current = [], {}

    def record(base, action):
        current[id(base)][2].append(np.array(action, dtype=np.float64))

    cls = type(worker.envs[0].unwrapped)
    many = cls.__dict__.get("step_many")
    for env in worker.envs:
        base = env.unwrapped

        def reset(*, seed=None, options=None, _orig=base.reset, _base=base):
            out = _orig(seed=seed, options=options)
            episode = (_base.data.qpos.copy(), _base.data.qvel.copy(), [])
            episodes.append(episode)
            current[id(_base)] = episode
            return out

        def step(action, _orig=base.step, _base=base):
            record(_base, action)
            return _orig(action)

        base.reset = reset
        if many is None:
            base.step = step
    if many is not None:

        def step_many(envs, actions):
            for base, action in zip(envs, actions, strict=True):
                record(base, action)
            return many.__func__(envs, actions)

        cls.step_many = staticmethod(step_many)
    try:
        worker.run(es.ask(), range(population))
    finally:
        if many is not None:
            cls.step_many = many
        worker.close()
    return [(q, v, np.stack(c)) for q, v, c in episodes if c]


def _replay_worker(args) -> int:
    env_id, kwargs, deadline, episodes = args
    import sacrl.envs  # noqa: F401

    env = gym.make(env_id, **kwargs).unwrapped
    model, data, skip = env.model, env.data, env.frame_skip
    steps = 0
    while time.time() < deadline:
        for qpos, qvel, controls in episodes:
            mujoco.mj_resetData(model, data)
            data.qpos[:], data.qvel[:] = qpos, qvel
            mujoco.mj_forward(model, data)
            for ctrl in controls:
                data.ctrl[:] = ctrl
                mujoco.mj_step(model, data, nstep=skip)
            steps += len(controls)
    return steps


def run_raw_replay(env_cfg, population, limit, seconds, workers) -> float:
    """``raw`` on sacrl's own trajectories: the recorded states and controls of a generation
    replayed through bare ``mj_step`` on every core (the physics of exactly the states the
    rollouts visit; random controls visit other, cheaper ones on Ant)."""
    episodes = record_generation(env_cfg, population, limit)
    return on_every_core(_replay_worker, env_cfg, episodes, seconds, workers)


def run_sequential(env_cfg, population, limit, seconds) -> float:
    """Report 004's loop: member by member, wrapped env, a forward per step, no batching."""
    spec = spec_for(env_cfg)
    env = gym.make(env_cfg["id"], max_episode_steps=limit, **env_cfg["kwargs"])
    rng = np.random.default_rng(0)
    theta = spec.init(rng)
    sizes = spec.sizes
    low, high = np.array(spec.act_low), np.array(spec.act_high)
    frames, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(population):
            params = theta + 0.02 * rng.standard_normal(theta.size).astype(np.float32)
            layers, off = [], 0
            for a, b in zip(sizes[:-1], sizes[1:], strict=True):
                layers.append((params[off : off + a * b].reshape(a, b), params[off + a * b :][:b]))
                off += a * b + b
            obs, _ = env.reset()
            done = False
            while not done:
                h = obs.astype(np.float32)
                for j, (w, b) in enumerate(layers):
                    h = h @ w + b
                    h = np.maximum(h, 0) if j < len(layers) - 1 else h
                act = low + (np.tanh(h) + 1) * 0.5 * (high - low)
                obs, _, terminated, truncated, _ = env.step(act)
                done = terminated or truncated
                frames += 1
            if time.perf_counter() - start >= seconds:
                break
    return frames / (time.perf_counter() - start)


TARGETS = {"Ant": (0.70, 1.6), "Reacher": (0.50, 3.0)}  # issue 6: x raw rate, x sequential


def table(record: dict) -> str:
    lines = [
        "# ES population evaluation throughput",
        "",
        f"`{record['command']}` ({time.strftime('%Y-%m-%d %H:%M')}, {record['cpus']} cores, "
        f"{record['workers']} workers, lockstep batches of {record.get('batch_size')} members: "
        f"`algo.lockstep_members`'s default). {record['note']}",
        "",
        "Env frames per second, medians over rounds (methods alternate within a round). "
        "`sacrl`: whole ES generations with one worker per core; `sacrl_1`: one worker; "
        "`raw`: `mujoco.mj_step` with random controls on every core; `raw_same`: bare "
        "`mj_step` replaying the start states and controls of one of sacrl's generations on "
        "every core (the ceiling for the states the rollouts really visit); "
        "`sequential`: report 004's member-by-member loop through the wrapped gymnasium env, "
        "one process.",
        "",
        "| env | sacrl | sacrl_1 | raw | raw_same | sequential | sacrl / raw (target) | "
        "sacrl / raw_same (target) | sacrl / sequential (target) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in record["results"].items():
        med, (t_raw, t_seq) = r["median"], TARGETS.get(name, (None, None))
        lines.append(
            f"| {name} (population {r['population']}, episodes <= {r['episode_limit']}) | "
            f"{med['sacrl']:,.0f} | {med['sacrl_1']:,.0f} | {med['raw']:,.0f} | "
            f"{med['raw_same']:,.0f} | {med['sequential']:,.0f} | {r['vs_raw']:.2f} ({t_raw}) | "
            f"{r['vs_raw_same']:.2f} ({t_raw}) | {r['vs_sequential']:.2f}x ({t_seq}x) |"
        )
    return "\n".join(lines) + "\nPer-round values: `es_throughput.json`.\n"


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--envs", nargs="+", default=list(CASES))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--workers", type=int, default=os.cpu_count())
    p.add_argument("--note", default="")
    args = p.parse_args()
    results = {}
    for name in args.envs:
        env_cfg, population, limit = CASES[name]
        runs = {"sacrl": [], "sacrl_1": [], "raw": [], "raw_same": [], "sequential": []}
        for r in range(args.repeats):
            runs["sacrl"].append(run_sacrl(env_cfg, population, limit, args.seconds, args.workers))
            runs["raw"].append(run_raw(env_cfg, limit, args.seconds, args.workers))
            runs["raw_same"].append(
                run_raw_replay(env_cfg, population, limit, args.seconds, args.workers)
            )
            runs["sequential"].append(run_sequential(env_cfg, population, limit, args.seconds))
            runs["sacrl_1"].append(run_sacrl(env_cfg, population, limit, args.seconds, 1))
            print(name, r, {k: round(v[-1]) for k, v in runs.items()}, flush=True)
        med = {k: statistics.median(v) for k, v in runs.items()}
        results[name] = {
            "population": population,
            "episode_limit": limit,
            "runs": runs,
            "median": med,
            "vs_raw": med["sacrl"] / med["raw"],
            "vs_raw_same": med["sacrl"] / med["raw_same"],
            "vs_sequential": med["sacrl"] / med["sequential"],
            "one_worker_vs_sequential": med["sacrl_1"] / med["sequential"],
        }
    record = {
        "command": "python " + shlex.join(sys.argv),
        "workers": args.workers,
        "batch_size": default_batch(),
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "note": args.note,
        "results": results,
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "es_throughput.json").write_text(json.dumps(record, indent=2))
    (RESULTS / "es_throughput.md").write_text(table(record))
    print(json.dumps({k: {m: v[m] for m in ("median", "vs_raw", "vs_raw_same", "vs_sequential")}
                      for k, v in results.items()}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
