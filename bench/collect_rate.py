"""Collection alone: milliseconds per training frame of TorchRL's Collector and of sacrl's
DirectCollector, on the same env and acting policy, in one process, taking turns.

Per env and algo: two copies of the env (the same seed) and the algo's acting module (its
default networks, untrained), one collector on each; after two untimed batches each, the two
collect ``--batches`` batches in turn, ``--repeats`` times, their order swapped each repeat.
Also the gymnasium env stepped alone with the same policy's actions precomputed (what no
collector can save). The policy acts (no random warm-up). The batches the two produce are
the same numbers (tests/test_direct_collector.py); here they differ, because the two draw
from one global RNG in turn.

    python bench/collect_rate.py --repeats 5 --note "nothing else ran"
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import sys
import time

from _common import host, write_results  # bench/, the script's own folder

KINDS = ("torchrl", "direct", "gym")


def build(algo: str, env_name: str):
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from sacrl.algos import SeedView
    from sacrl.app import config_dir
    from sacrl.envs import make_train_env

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={algo}", f"env={env_name}",
                                            "offpolicy.init_random_frames=0"])  # fmt: skip
    envs = [make_train_env(cfg.env, seed=0) for _ in range(3)]
    agent = instantiate(cfg.algo, _convert_="all")(envs[0], device="cpu")
    return cfg, envs, SeedView(agent, 0).policy


def collectors(cfg, envs, policy) -> dict:
    from sacrl.loops.offpolicy.collect import DirectCollector, make_collector, torchrl_collector

    direct = make_collector(cfg, envs[1], policy, "cpu", frames_done=0)
    assert isinstance(direct, DirectCollector), "the pair is not one DirectCollector takes"
    frames = cfg.offpolicy.frames_per_batch
    torchrl = torchrl_collector(envs[0], policy, frames, 0, "cpu")  # what it replaces
    return {"torchrl": iter(torchrl), "direct": iter(direct)}


def gym_steps(env, policy, frames: int):
    """A timer of ``frames`` gymnasium steps with actions the policy chose beforehand."""
    import torch

    gym = env.base_env._env
    obs, _ = gym.reset()
    with torch.no_grad():
        action = policy.module(torch.as_tensor(obs).float()).numpy()

    def run() -> float:
        t0 = time.perf_counter()
        for _ in range(frames):
            _, _, terminated, truncated, _ = gym.step(action)
            if terminated or truncated:
                gym.reset()
        return time.perf_counter() - t0

    return run


def measure(algo: str, env_name: str, args) -> dict:
    import torch

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    cfg, envs, policy = build(algo, env_name)
    sources = collectors(cfg, envs, policy)
    frames = args.batches * int(cfg.offpolicy.frames_per_batch)

    def timer(source):
        def run() -> float:
            t0 = time.perf_counter()
            for _ in range(args.batches):
                next(source)
            return time.perf_counter() - t0

        return run

    timers = {k: timer(s) for k, s in sources.items()}
    timers["gym"] = gym_steps(envs[2], policy, frames)
    for source in sources.values():  # untimed
        next(source), next(source)
    ms = {k: [] for k in KINDS}
    for r in range(args.repeats):
        for kind in KINDS if r % 2 == 0 else KINDS[::-1]:
            ms[kind].append(1000 * timers[kind]() / frames)
    med = {k: statistics.median(v) for k, v in ms.items()}
    print(
        f"{env_name} {algo}: " + ", ".join(f"{k} {v:.3f}" for k, v in med.items()), file=sys.stderr
    )
    return {"env": env_name, "algo": algo, "frames": frames, "ms_per_frame": ms, "median": med}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant", "ant_3leg", "stairs"])
    p.add_argument("--algos", nargs="+", default=["sac", "td3"])
    p.add_argument("--batches", type=int, default=20, help="timed batches of 50 frames")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--note", default="", help="what else ran on the host")
    p.add_argument("--name", default="collect_rate")
    args = p.parse_args()
    start = time.strftime("%Y-%m-%d %H:%M")
    meta = {"command": "python bench/" + shlex.join([sys.argv[0].split("/")[-1], *sys.argv[1:]]),
            "host": host(), "start": start, "note": args.note}  # fmt: skip
    t0 = time.perf_counter()
    rows = [measure(a, e, args) for e in args.envs for a in args.algos]
    meta["minutes"] = (time.perf_counter() - t0) / 60
    h = meta["host"]
    body = [
        f"Host: {h['cpu']}, {h['cores']} cores; torch threads {args.threads}; {start}, "
        f"{meta['minutes']:.1f} min. Beside it: {args.note or 'not recorded'}.",
        "",
        f"Milliseconds per frame, median of {args.repeats} turns of {args.batches} batches of "
        "50 frames each (the policy acting, each algo's default networks). `gym`: the "
        "gymnasium env alone, stepped with one fixed action (MuJoCo and the env's Python).",
        "",
        "| env | algo | TorchRL Collector | DirectCollector | saved | direct / torchrl | "
        "gymnasium alone | direct less gymnasium |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        m = r["median"]
        body.append(
            f"| {r['env']} | {r['algo']} | {m['torchrl']:.3f} | {m['direct']:.3f} | "
            f"{m['torchrl'] - m['direct']:.3f} | {m['direct'] / m['torchrl']:.2f} | "
            f"{m['gym']:.3f} | {m['direct'] - m['gym']:.3f} |"
        )
    write_results(args.name, meta, rows, body)


if __name__ == "__main__":
    main()
