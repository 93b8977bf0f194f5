"""Where a stairs policy stops: its deterministic episodes followed step by step.

``python bench/stairs_probe.py RUN_DIR [RUN_DIR ...] [--ckpt last|best] [--episodes 10]``

For each run folder of ``env=stairs`` (SAC, SAC-V, TD3 or ES), its checkpoint's
deterministic policy runs ``--episodes`` episodes, one at a time from the run's evaluation
seed and the seeds after it (not the run's own evaluation episodes, which step side by side
and so start from other states: the returns differ from its ``metrics.csv``). The torso is
followed: how each episode ended (the time limit, or unhealthy: a fall or a flip), the
highest step it stood over, how far up the stairs it got (y), how far it drifted sideways
(x; the stairs are ``stair_width`` wide and the floor is removed), how far it travelled over
the ground (an ant that stands still: about 0) and, for the episodes that ended at the time
limit, how far ahead the next riser was at the end (an ant pressed against a riser it
cannot climb ends within a body length of it), and the reward's two distance terms from the
path: the progress toward the target and the penalty for each step that moved away from it.
Writes ``<name>.json`` and ``<name>.md`` under ``bench/results/``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.envs import make_env
from sacrl.evaluate import load_policy
from sacrl.rundir import EVAL_SEED_OFFSET
from sacrl.video import gym_env

RESULTS = Path(__file__).parent / "results"
MAX_STEPS = 100_000


def probe_episode(env, policy, seed: int) -> dict:
    """One deterministic episode; the torso's path and how the episode ended."""
    raw = gym_env(env).unwrapped
    env.set_seed(int(seed))
    start = env.reset()
    path = [raw.data.qpos[:3].copy()]
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        out = env.rollout(
            MAX_STEPS,
            policy,
            tensordict=start,
            auto_reset=False,
            break_when_any_done=True,
            callback=lambda *_: path.append(raw.data.qpos[:3].copy()),
        )
    path.append(raw.data.qpos[:3].copy())  # the rollout calls back after every step but the last
    path = np.asarray(path)
    assert len(path) == out.shape[0] + 1, (len(path), out.shape)
    stairs = raw.stairs
    steps = stairs.steps_under(path)
    top = int(steps.max())
    end_y = float(path[-1, 1])
    next_riser = stairs.step_front(top + 1) if top < stairs.n_steps else None
    # the reward's distance terms from the path (each step starts where the last one ended)
    away = np.linalg.norm(path[:, :2] - stairs.target_centre[:2], axis=1)
    grew = int((away[1:] > away[:-1]).sum())
    ended_unhealthy = bool(out["next", "terminated"][-1])
    return {
        "length": int(out.shape[0]),
        "return": float(out["next", "reward"].sum()),
        "ended": "unhealthy" if ended_unhealthy else "time limit",
        "highest_step": top,
        "final_step": int(steps[-1]),
        "max_y": float(path[:, 1].max()),
        "final_y": end_y,
        "max_abs_x": float(np.abs(path[:, 0]).max()),
        "path_length": float(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1).sum()),
        "final_z": float(path[-1, 2]),
        "to_next_riser": None if next_riser is None else next_riser - end_y,
        "progress_reward": float(raw._forward_reward_weight * (away[0] - away[-1]) / raw.dt),
        "steps_moving_away": grew,
        "away_penalty": -float(raw._distance_penalty * grew),
        "healthy_reward": float(raw._healthy_reward * (len(path) - 1 - int(ended_unhealthy))),
    }


def probe_run(run_dir: Path, which: str, episodes: int) -> dict:
    cfg, env_cfg, algo, counters = load_policy(run_dir, which)
    if env_cfg.get("name") != "stairs":
        raise SystemExit(f"{run_dir}: env {env_cfg.get('name')!r}, not stairs")
    seed = int(cfg.seed) + EVAL_SEED_OFFSET
    env = make_env(env_cfg, seed=seed)
    try:
        found = [probe_episode(env, algo.policy, seed + i) for i in range(episodes)]
    finally:
        env.close()
    return {"run": str(run_dir), "checkpoint": which, "frames": counters.get("frames"),
            "episodes": found}  # fmt: skip


def rest(episode: dict) -> float:
    """The return less its progress, moving-away and healthy terms: minus the control cost
    (the contact cost is off in the stairs presets), a check on the terms above."""
    terms = ("progress_reward", "away_penalty", "healthy_reward")
    return episode["return"] - sum(episode[k] for k in terms)


def summary_row(probe: dict) -> list[str]:
    eps = probe["episodes"]
    ended = [e["ended"] for e in eps]
    timed = [e for e in eps if e["ended"] == "time limit" and e["to_next_riser"] is not None]
    steps = [e["highest_step"] for e in eps]
    return [
        Path(probe["run"]).name,
        str(probe["frames"]),
        f"{np.mean([e['return'] for e in eps]):.1f}",
        f"{ended.count('unhealthy')}/{len(eps)}",
        f"{np.mean([e['length'] for e in eps]):.0f}",
        " ".join(str(s) for s in sorted(steps)),
        f"{np.median([e['max_y'] for e in eps]):.2f}",
        f"{np.median([e['max_abs_x'] for e in eps]):.2f}",
        f"{np.median([e['path_length'] for e in eps]):.2f}",
        f"{np.mean([e['progress_reward'] for e in eps]):.1f}",
        f"{np.mean([e['away_penalty'] for e in eps]):.1f}",
        f"{np.mean([e['steps_moving_away'] / e['length'] for e in eps]):.2f}",
        f"{np.mean([e['healthy_reward'] for e in eps]):.1f}",
        f"{np.mean([rest(e) for e in eps]):.1f}",
        f"{np.median([e['to_next_riser'] for e in timed]):.2f}" if timed else "-",
    ]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--ckpt", default="last", choices=("last", "best"))
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--name", default="stairs_probe")
    args = p.parse_args()
    torch.set_num_threads(1)
    probes = [probe_run(r, args.ckpt, args.episodes) for r in args.runs]
    head = ["run", "frames", "return", "unhealthy", "length", "highest step per episode",
            "max y (median, m)", "max abs x (median, m)", "torso path (median, m)",
            "progress reward (mean)", "moving-away penalty (mean)", "share of steps moving away",
            "healthy reward (mean)", "the rest: control cost (mean)",
            "time-limit episodes: next riser ahead (median, m)"]  # fmt: skip
    lines = [
        f"# {args.name}",
        "",
        f"`python bench/stairs_probe.py {' '.join(map(str, args.runs))} --ckpt {args.ckpt} "
        f"--episodes {args.episodes}`",
        "",
        "Deterministic episodes, one at a time from each run's evaluation seed and the seeds "
        "after it (not the run's own evaluation episodes: other starts, other returns). The "
        "first riser is at y = 1 m, each step 1 m deep and 0.2 m high; the ant starts at "
        "y = 0, facing up the stairs.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
        *("| " + " | ".join(summary_row(pr)) + " |" for pr in probes),
    ]
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    (RESULTS / f"{args.name}.json").write_text(json.dumps(probes, indent=1))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
