"""End to end, the update alone and Stable-Baselines3, interleaved in one process.

On the 2-core hosts the same measurement spreads by up to 20% from one process to the next
(update-only Reacher TD3: 82.2 and 112.0 updates/s in one window), more than the margins of
the targets below. So the four kinds share one process per env and algo, in chunks, their
order rotated each round, and each round's ratios compare chunks taken a minute apart on the
same process:

- ``update``: the running agent's update (``update_rate.update``, as the loop calls it) on
  one batch drawn from the run's replay buffer, ``--updates`` timed after 5 untimed; the
  agent's state and the RNG are put back afterwards, so the run goes on as if it had not
  happened.
- ``sacrl``: the run's own loop (``OffPolicyLoop.run``) with evaluation off, for ``--frames``
  frames: frames/s from the call to the moment its stop is granted (the checkpoint a stop
  writes is outside).
- ``sacrl_eval``: the same loop with the default evaluation (``eval.every=2500``, 10
  episodes) for 2,500 frames, so the chunk holds exactly one evaluation, the default
  schedule's share.
- ``sb3``: Stable-Baselines3's SAC or TD3 with the same settings (``_common.sb3_model``),
  its ``learn`` continued for ``--sb3-frames`` frames: frames/s between the chunk's first
  and last step callbacks.
- ``sacrl_eval_unsplit`` (with ``--eval-unsplit``): a second run of the same settings with
  ``runtime.eval_helper=false`` (every episode of the in-loop evaluation in the loop's
  process; the first run shares them with its helper process where ``auto`` starts one, at
  2 threads), chunks as ``sacrl_eval``'s.

Each loop chunk also times the loop's own updates (the agent's ``update`` calls), and the
tables give the update's share of the chunk's seconds: the same end-to-end / update ratio,
taken within one chunk, where the interleaved ratios compare chunks a minute apart on a
host whose speed moves by up to 20% between them.

Both tools pass their 1,000 random frames and 500 learning frames before the first round.
Every run is one process at ``--threads`` torch threads, batch 256, each algo's default
networks, one update per frame, ``offpolicy.log_every`` and the evaluation at the defaults
of ``conf/``. The tables quote each kind's median chunk rate and the median of the
rounds' ratios.

    python bench/end_to_end_ab.py --rounds 5 --note 'the study runs paused'
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

import torch
from _common import commit, host, sacrl_config, sacrl_overrides, sb3_model, write_results
from update_rate import update  # bench/, the script's own folder

KINDS = ("update", "sacrl", "sacrl_eval", "sb3")
EVAL_EVERY = 2500  # conf/'s eval.every
WARMUP, LEARNING = 1000, 500  # random frames, then learning frames, before the first round
TARGETS = {"off_over_update": 0.9, "eval_over_update": 0.8, "sacrl_over_sb3": 1.5}
RATIOS = {  # ratio name -> (numerator, denominator); TARGETS' names
    "off_over_update": ("sacrl", "update"),
    "eval_over_update": ("sacrl_eval", "update"),
    "sacrl_over_sb3": ("sacrl", "sb3"),
}
# --eval-unsplit: a second run with runtime.eval_helper=false, the in-loop evaluation's
# episodes all in the loop's process, against the update and the first run's evaluation
UNSPLIT = "sacrl_eval_unsplit"
UNSPLIT_RATIOS = {"unsplit_over_update": (UNSPLIT, "update"),
                  "eval_over_unsplit": ("sacrl_eval", UNSPLIT)}  # fmt: skip
# Beside the targets: sacrl's update against SB3's (its ``train`` call, one gradient step,
# timed inside the sb3 chunks), and the most sacrl / SB3 could be with a loop that cost
# nothing beside its update (update / sb3).
BOUNDS = {"update_over_sb3_update": ("update", "sb3_update"),
          "update_over_sb3": ("update", "sb3")}  # fmt: skip


class Run:
    """A sacrl run of one env and algo in a temporary folder, driven chunk by chunk."""

    def __init__(self, env: str, algo: str, args, stack, extra=()):
        from sacrl.loops.offpolicy import opened_run
        from sacrl.schema import validate

        cfg = sacrl_config(sacrl_overrides(
            algo, env, WARMUP, 10**7, args.threads,
            ["offpolicy.log_every=1000", f"eval.every={EVAL_EVERY}", "eval.episodes=10", *extra],
        ))  # fmt: skip
        validate(cfg)
        self.dir = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        self.loop = stack.enter_context(opened_run(cfg, self.dir))
        self.lane = self.loop.lanes[0]
        self.update_s = 0.0  # seconds inside the loop's updates (``share``)
        group_update = self.loop.group.update

        def timed_update(*a, **kw):
            t0 = time.perf_counter()
            out = group_update(*a, **kw)
            self.update_s += time.perf_counter() - t0
            return out

        self.loop.group.update = timed_update
        self.shares: list[float] = []  # each frames chunk's update seconds / its seconds
        self.frames(WARMUP + LEARNING, evaluate=False)
        self.shares.clear()

    def frames(self, n: int, evaluate: bool) -> float:
        """The loop for ``n`` more frames; frames/s up to the stop."""
        self.lane.s.eval_every = EVAL_EVERY if evaluate else 0
        start, end = self.loop.counters.frames, self.loop.counters.frames + n
        granted = {}

        def stop() -> bool:
            if self.loop.counters.frames < end:
                return False
            granted["t"] = time.perf_counter()
            return True

        self.loop.stop_requested = stop
        self.update_s, t0 = 0.0, time.perf_counter()
        self.loop.run()
        self.shares.append(self.update_s / (granted["t"] - t0))
        return (self.loop.counters.frames - start) / (granted["t"] - t0)

    def updates(self, n: int) -> float:
        """``n`` updates of the run's agent on one replay batch; the agent and RNG put back."""
        saved = copy.deepcopy(self.lane.algo.state_dict()), torch.get_rng_state()
        batch = self.lane.sample(1)[0]
        for _ in range(5):
            update(self.loop.group, batch)
        t0 = time.perf_counter()
        for _ in range(n):
            out = update(self.loop.group, batch)
        float(next(iter(out.values())).sum())  # nothing left queued
        rate = n / (time.perf_counter() - t0)
        self.lane.algo.load_state_dict(saved[0])
        torch.set_rng_state(saved[1])
        return rate

    def eval_lengths(self) -> list[float]:
        from sacrl.metrics import read_metrics

        rows = read_metrics(self.dir / "metrics.csv")
        return [float(r["eval/length_mean"]) for r in rows if r.get("eval/length_mean")]


class SB3:
    """Stable-Baselines3's model of the same env and algo, its ``learn`` continued chunk by
    chunk."""

    def __init__(self, env: str, algo: str, args):
        from stable_baselines3.common.callbacks import BaseCallback

        self.model = sb3_model(algo, env, WARMUP, args.threads)
        self.times: list[float] = []
        times = self.times

        class Clock(BaseCallback):
            def _on_step(self) -> bool:
                times.append(time.perf_counter())
                return True

        self.clock = Clock()
        self.train_s: list[float] = []  # each gradient step's time (SB3's ``train``)
        train, train_s = self.model.train, self.train_s

        def timed_train(*a, **kw):
            t0 = time.perf_counter()
            train(*a, **kw)
            train_s.append(time.perf_counter() - t0)

        self.model.train = timed_train
        self.update_rates: list[float] = []  # SB3's own updates/s, one per chunk
        self.frames(WARMUP + LEARNING)
        self.update_rates.clear()

    def frames(self, n: int) -> float:
        self.times.clear()
        self.train_s.clear()
        self.model.learn(total_timesteps=n, reset_num_timesteps=False, callback=self.clock)
        self.update_rates.append(len(self.train_s) / sum(self.train_s))
        return (len(self.times) - 1) / (self.times[-1] - self.times[0])


def cell(env: str, algo: str, args) -> dict:
    with ExitStack() as stack:
        run, sb3 = Run(env, algo, args, stack), SB3(env, algo, args)
        chunk = {
            "update": lambda: run.updates(args.updates),
            "sacrl": lambda: run.frames(args.frames, evaluate=False),
            "sacrl_eval": lambda: run.frames(EVAL_EVERY, evaluate=True),
            "sb3": lambda: sb3.frames(args.sb3_frames),
        }
        kinds, runs = KINDS, {"sacrl": run, "sacrl_eval": run}  # runs: chunks time updates
        if args.eval_unsplit:
            second = runs[UNSPLIT] = Run(env, algo, args, stack, ["runtime.eval_helper=false"])
            chunk[UNSPLIT] = lambda: second.frames(EVAL_EVERY, evaluate=True)
            kinds = (*kinds, UNSPLIT)
        rates: dict[str, list[float]] = {k: [] for k in kinds}
        shares: dict[str, list[float]] = {k: [] for k in runs}
        for r in range(args.rounds):
            for kind in kinds[r % len(kinds) :] + kinds[: r % len(kinds)]:
                rates[kind].append(chunk[kind]())
                if kind in runs:
                    shares[kind].append(runs[kind].shares[-1])
                print(f"{env} {algo} round {r} {kind}: {rates[kind][-1]:.1f}/s", flush=True)
        lengths = run.eval_lengths()
        rates["sb3_update"] = sb3.update_rates
    pairs = {**RATIOS, **BOUNDS, **(UNSPLIT_RATIOS if args.eval_unsplit else {})}
    ratios = {
        name: [a / b for a, b in zip(rates[num], rates[den], strict=True)]
        for name, (num, den) in pairs.items()
    }
    return {
        "env": env, "algo": algo, "rates": rates, "ratios": ratios,
        "median": {k: statistics.median(v) for k, v in rates.items()},
        "ratio": {k: statistics.median(v) for k, v in ratios.items()},
        "eval_length_mean": lengths,
        "update_share": shares,
        "update_share_median": {k: statistics.median(v) for k, v in shares.items()},
    }  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--algos", nargs="+", default=["sac", "td3"])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--updates", type=int, default=600, help="timed updates a chunk")
    p.add_argument("--frames", type=int, default=600, help="sacrl frames a chunk (k x 50)")
    p.add_argument("--sb3-frames", type=int, default=600, help="SB3 frames a chunk")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--eval-unsplit", action="store_true",
                   help="also a run with runtime.eval_helper=false")  # fmt: skip
    p.add_argument("--note", default="", help="what else ran on the host")
    p.add_argument("--name", default="end_to_end_ab")
    args = p.parse_args()
    meta = {"command": "python bench/end_to_end_ab.py " + " ".join(sys.argv[1:]),
            "host": host(), "commit": commit(), "date": time.strftime("%Y-%m-%d %H:%M"),
            "note": args.note, **{k: v for k, v in vars(args).items() if k != "note"}}  # fmt: skip
    t0 = time.perf_counter()
    rows = [cell(env, algo, args) for env in args.envs for algo in args.algos]
    meta["minutes"] = (time.perf_counter() - t0) / 60
    write_results(args.name, meta, rows, table(rows, meta))


def table(rows: list[dict], meta: dict) -> list[str]:
    h = meta["host"]
    lines = [
        f"Host: {h['cpu']}, {h['cores']} cores; torch threads {meta['threads']} in the one "
        f"process of each env and algo; commit {meta['commit']}; {meta['date']}, "
        f"{meta['minutes']:.1f} min. Beside it: {meta['note'] or 'nothing noted'}.",
        "",
        f"{meta['rounds']} rounds a cell, each of one chunk per kind (order rotated): "
        f"{meta['updates']} updates, {meta['frames']} frames evaluation off, {EVAL_EVERY} frames "
        f"with one evaluation of 10 episodes, {meta['sb3_frames']} SB3 frames. Rates: median "
        "chunk; ratios: median of the rounds' ratios (targets in brackets, **bold** = missed).",
        "",
        "| env | algo | update/s | sacrl f/s | sacrl_eval f/s | SB3 f/s | "
        + " | ".join(f"{n} (>= {TARGETS[n]})" for n in RATIOS)
        + " |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        med = " | ".join(f"{r['median'][k]:.1f}" for k in KINDS)
        rat = " | ".join(
            f"**{r['ratio'][n]:.2f}**" if r["ratio"][n] < TARGETS[n] else f"{r['ratio'][n]:.2f}"
            for n in RATIOS
        )
        lines.append(f"| {r['env']} | {r['algo']} | {med} | {rat} |")
    lines += ["", "The update's share of each loop chunk (seconds inside the loop's own updates "
              "over the chunk's seconds, both in the same chunk, so a host that speeds up or slows "
              "down between chunks moves it little): the end-to-end / update ratio as the "
              "loop's own updates ran, medians of the chunks (every chunk's in brackets):", "",
              "| env | algo | " + " | ".join(f"{k} share" for k in rows[0]["update_share"])
              + " |", "|---|---|" + "---|" * len(rows[0]["update_share"])]  # fmt: skip
    for r in rows:
        cells = [f"{r['update_share_median'][k]:.2f} ("
                 + ", ".join(f"{x:.2f}" for x in v) + ")"
                 for k, v in r["update_share"].items()]  # fmt: skip
        lines.append(f"| {r['env']} | {r['algo']} | " + " | ".join(cells) + " |")
    lines += ["", "SB3's own update (its `train` call, one gradient step, timed inside the sb3 "
              "chunks) against sacrl's, and `update / sb3`: the most sacrl / SB3 could be if "
              "sacrl's loop cost nothing beside its update (medians of the rounds' ratios):",
              "", "| env | algo | SB3 updates/s | update / SB3 update | update / sb3 |",
              "|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r['env']} | {r['algo']} | {r['median']['sb3_update']:.1f} | "
                     + " | ".join(f"{r['ratio'][n]:.2f}" for n in BOUNDS) + " |")  # fmt: skip
    lines += unsplit_lines([r for r in rows if UNSPLIT in r["median"]])
    lines += ["", "Every round's ratios, and the evaluations' mean episode lengths:", "",
              "| env | algo | " + " | ".join(RATIOS) + " | eval lengths |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        each = " | ".join(", ".join(f"{x:.2f}" for x in r["ratios"][n]) for n in RATIOS)
        lengths = ", ".join(f"{x:.0f}" for x in r["eval_length_mean"])
        lines.append(f"| {r['env']} | {r['algo']} | {each} | {lengths} |")
    return lines


def unsplit_lines(rows: list[dict]) -> list[str]:
    """The table of the ``--eval-unsplit`` run: its rate, its ratios' medians and every
    round's ``eval_over_unsplit``."""
    if not rows:
        return []
    lines = ["", "`--eval-unsplit`: the same run with `runtime.eval_helper=false` (the default "
             f"evaluation all in the loop's process, chunks as sacrl_eval's; {UNSPLIT}), medians "
             "of the rounds' ratios, and every round's eval_over_unsplit:", "",
             f"| env | algo | {UNSPLIT} f/s | " + " | ".join(UNSPLIT_RATIOS) + " | rounds |",
             "|---|---|---|" + "---|" * len(UNSPLIT_RATIOS) + "---|"]  # fmt: skip
    for r in rows:
        each = ", ".join(f"{x:.2f}" for x in r["ratios"]["eval_over_unsplit"])
        lines.append(f"| {r['env']} | {r['algo']} | {r['median'][UNSPLIT]:.1f} | "
                     + " | ".join(f"{r['ratio'][n]:.2f}" for n in UNSPLIT_RATIOS)
                     + f" | {each} |")  # fmt: skip
    return lines


if __name__ == "__main__":
    main()
