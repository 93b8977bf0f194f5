"""The stairs env's step: the scalar step it had, its ``step`` today, and ``step_many``.

ES steps a batch of members in lockstep; with ``step_many`` (Reacher, Ant, and now stairs)
the physics runs per member and the observation, reward, health and info once for the
batch. Four ways to step the same 64 envs, taking turns in one process, 50 steps each turn,
every turn from the same reset states and actions:

- ``scalar``: the scalar step the env had before ``step_many`` (kept in the tests as the
  specification the batched step reproduces bit for bit, ``tests/envs/test_stairs.py``),
  one env after another, as ES's member-by-member path called it;
- ``step``: today's ``env.step``, one env after another (what SAC's collector and
  evaluation call: ``step_many`` on one env);
- ``step_many``: one ``AntStairsEnv.step_many`` call for all 64 (ES's lockstep path);
- ``physics``: the MuJoCo calls alone (``mj_step`` for the frame skip and
  ``mj_rnePostConstraint``): the floor under any env code.

    python bench/stairs_step.py --repeats 7 --note "nothing else ran"
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repo root, for tests/
from _common import host, write_results  # noqa: E402  (bench/, the script's own folder)

from sacrl.envs.stairs import AntStairsEnv  # noqa: E402
from tests.envs.test_stairs import reference_step  # noqa: E402

WAYS = ("scalar", "step", "step_many", "physics")


def physics(envs, actions) -> None:
    for env, action in zip(envs, actions, strict=True):
        env.data.ctrl[:] = action
        mujoco.mj_step(env.model, env.data, nstep=env.frame_skip)
        mujoco.mj_rnePostConstraint(env.model, env.data)


def one_step(way: str, envs, actions) -> None:
    if way == "step_many":
        AntStairsEnv.step_many(envs, actions)
    elif way == "physics":
        physics(envs, actions)
    else:
        step = reference_step if way == "scalar" else AntStairsEnv.step
        for env, action in zip(envs, actions, strict=True):
            step(env, action)


def turn(way: str, envs, actions: np.ndarray, seed: int) -> float:
    """ms per env step over ``len(actions)`` lockstep steps from the same resets."""
    for k, env in enumerate(envs):
        env.reset(seed=seed + k)
    t0 = time.perf_counter()
    for step_actions in actions:
        one_step(way, envs, step_actions)
    return 1e3 * (time.perf_counter() - t0) / (len(actions) * len(envs))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--note", default="")
    p.add_argument("--name", default="stairs_step")
    args = p.parse_args()
    meta = {"host": host(), "command": "python bench/stairs_step.py " + shlex.join(sys.argv[1:])}
    envs = [AntStairsEnv() for _ in range(args.envs)]
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (args.steps, args.envs, 8))
    ms = {way: [] for way in WAYS}
    for r in range(args.repeats):
        order = WAYS[r % 4 :] + WAYS[: r % 4]  # each way first in some turn
        for way in order:
            ms[way].append(turn(way, envs, actions, seed=100 * r))
    med = {way: statistics.median(v) for way, v in ms.items()}
    rows = [{"way": w, "ms_per_env_step": ms[w], "median": med[w]} for w in WAYS]
    h = meta["host"]
    lines = [
        f"Host: {h['cpu']}, {h['cores']} cores; {time.strftime('%Y-%m-%d %H:%M')}; "
        f"{args.envs} envs, {args.steps} lockstep steps a turn, {args.repeats} turns each, "
        f"the ways taking turns. Beside it: {args.note or 'not recorded'}.",
        "",
        "| way | ms per env step (median) | of the scalar step | over physics alone | turns |",
        "|---|---|---|---|---|",
    ]
    for w in WAYS:
        turns = ", ".join(f"{x:.3f}" for x in ms[w])
        lines.append(
            f"| {w} | {med[w]:.3f} | {med[w] / med['scalar']:.2f} | "
            f"{med[w] - med['physics']:.3f} | {turns} |"
        )
    write_results(args.name, meta, rows, lines)


if __name__ == "__main__":
    main()
