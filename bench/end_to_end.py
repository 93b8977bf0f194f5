"""End to end against the update alone, and against Stable-Baselines3, in one run on one host.

Per env and algo, four measurements, each in a fresh process, their order rotated from one
repeat to the next; the tables quote medians:

- ``update``: the native update alone on a fixed random batch (``update_rate.py``'s
  measurement): updates/s.
- ``sacrl``: sacrl's loop with evaluation off: env frames/s over the learning phase, from the
  metrics row at the end of the warm-up to the row at the window's end (``throughput.py``'s
  rate, ``learning_phase``).
- ``sacrl_eval``: the same with the default evaluation (``eval_every=2500``,
  ``eval_episodes=10``). ``--frames`` is a multiple of 2,500, so the timed window holds one
  evaluation per 2,500 frames, the default schedule's share. Both sacrl runs stop at the
  window's end (the budget is one batch further, so no evaluation at the budget is run
  outside the window, wasting quiet time).
- ``sacrl_overlap``: ``sacrl_eval`` with ``eval_overlap=true`` (the evaluation in its own
  process beside training). An evaluation still out at the window's end is waited for, and
  that wait counts in the window.
- ``sacrl_lag`` (with ``--kinds``): ``sacrl`` with ``offpolicy.collect_overlap=true``, the
  next batch collected in a thread while the updates run (acting one batch of updates late).
- ``sacrl_torchrl`` (with ``--kinds``): ``sacrl`` with TorchRL's ``Collector`` in place of
  ``DirectCollector`` (the same batches, tests/test_direct_collector.py), to show what
  stepping gymnasium directly saves.
- ``sb3``: Stable-Baselines3's SAC or TD3 with the same settings, evaluation off, over
  ``--sb3-frames`` learning frames (``throughput.py``'s ``run_sb3``).

All four: batch 256, the algo's default networks (sac 256-256, td3 400-300), one update per
frame, the same random warm-up and torch threads. ``--profile`` instead runs one
instrumented ``sacrl_eval`` run per env and algo and says where a learning-phase frame's
time goes (``instrument``, ``breakdown_ms``). ``--log`` keeps every measurement as it is
taken, and ``--from-log`` writes the results of a run that was cut short.

    python bench/end_to_end.py --repeats 4 --note "nothing else ran"
    python bench/end_to_end.py --repeats 4 --before-repeat ./pause.sh --after-repeat ./resume.sh
    python bench/end_to_end.py --profile --repeats 2     # -> end_to_end_profile.md
"""

from __future__ import annotations

import argparse
import functools
import json
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace

import throughput as tp  # bench/, the script's own folder
import update_rate as ur
from _common import host, write_results

KINDS = ("update", "sacrl", "sacrl_eval", "sacrl_overlap", "sb3")
LAG = "sacrl_lag"  # --kinds only: evaluation off, offpolicy.collect_overlap=true
TORCHRL = "sacrl_torchrl"  # --kinds only: evaluation off, TorchRL's Collector (not Direct)
GYM_ID = {v: k for k, v in tp.SACRL_ENV.items()}  # reacher -> Reacher-v5 (throughput's names)
EVAL_EPISODES = 10
EVAL = ["eval_every=2500", f"eval_episodes={EVAL_EPISODES}"]  # the defaults of conf/config.yaml
LOG_EVERY = 500  # metrics rows at the warm-up's end and the window's end (both sacrl kinds)
TARGETS = {"off_over_update": 0.9, "eval_over_update": 0.8, "overlap_over_update": 0.8,
           "sacrl_over_sb3": 1.5}  # fmt: skip
UPDATE = "update (the algorithm's step)"
# TorchRL's Collector: GymEnv, transforms, step_mdp, maybe_reset around the gymnasium step;
# DirectCollector (the default where it applies): its own conversions and reset bookkeeping.
ENV_ROW = "env wrappers (TorchRL's, or DirectCollector's conversions)"


@functools.cache
def nets(algo: str) -> tuple[str, ...]:
    """The algo's default hidden sizes, named, so every tool gets the same networks."""
    sizes = list(tp.sacrl_config([f"algo={algo}"]).algo.hidden_sizes)
    return (f"algo.hidden_sizes=[{','.join(map(str, sizes))}]",)


def run_settings(kind: str, algo: str, args) -> SimpleNamespace:
    """The namespace ``throughput.measure_one`` / ``update_rate.measure`` read."""
    evaluating = EVAL if kind in ("sacrl_eval", "sacrl_overlap") else []
    overlap = ["eval_overlap=true"] if kind == "sacrl_overlap" else []
    overlap += ["offpolicy.collect_overlap=true"] if kind == LAG else []
    extra = [*nets(algo), f"log_every={LOG_EVERY}", *evaluating, *overlap]
    return SimpleNamespace(
        warmup=args.warmup,
        frames=args.frames,
        threads=args.threads,
        batch=256,
        updates=args.updates,
        extra=list(nets(algo)) if kind == "update" else extra,
    )


def measure(kind: str, env: str, algo: str, args) -> dict:
    """One measurement in a fresh process."""
    settings, t0 = run_settings(kind, algo, args), time.perf_counter()
    if kind == "update":
        res = {"rate": ur.measure(algo, env, settings)["updates_per_s"]}
    elif kind == "sb3":
        settings.frames = args.sb3_frames
        res = tp.measure_one("sb3", algo, GYM_ID[env], settings)
        res["rate"] = res["fps"]
    else:
        res = child(kind, env, algo, args)
        res["rate"] = res["fps"]
    return {**res, "process_s": time.perf_counter() - t0}


def child(kind: str, env: str, algo: str, args) -> dict:
    cmd = [sys.executable, __file__, "--child", kind, env, algo]
    cmd += ["--warmup", str(args.warmup), "--frames", str(args.frames)]
    cmd += ["--threads", str(args.threads)]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def run_window(kind: str, env: str, algo: str, args) -> dict:
    """Child process: sacrl's loop (``kind`` sacrl, sacrl_eval, or profile: sacrl_eval's
    settings, instrumented) from frame 0 to the window's end; its ``learning_phase``."""
    from sacrl.loops.offpolicy import opened_run
    from sacrl.metrics import read_metrics
    from sacrl.schema import validate

    s = run_settings("sacrl_eval" if kind == "profile" else kind, algo, args)
    overrides = tp.sacrl_overrides(algo, GYM_ID[env], s.warmup, s.frames, s.threads, s.extra)
    cfg = tp.sacrl_config(overrides)
    validate(cfg)
    end = int(cfg.total_frames)
    cfg.total_frames = end + int(cfg.offpolicy.frames_per_batch)  # no evaluation at the budget
    timers = Timers()
    if kind == TORCHRL:  # the collector sacrl used before DirectCollector, for comparison
        from sacrl.loops.offpolicy import collect

        collect.collects_directly = lambda env, policy: False
    with tempfile.TemporaryDirectory() as run_dir:
        with opened_run(cfg, run_dir) as loop:
            clock = instrument(loop, timers, s.warmup, end) if kind == "profile" else {}
            late = {"s": 0.0}

            def stop() -> bool:  # at the window's end: wait for evaluations still out
                if loop.counters.frames < end:
                    return False
                t0 = time.perf_counter()
                for lane in loop.lanes:
                    lane.write_rows(block=True)
                late["s"] = time.perf_counter() - t0
                return True

            loop.stop_requested = stop
            loop.run()
        res = tp.learning_phase(read_metrics(Path(run_dir) / "metrics.csv"), s.warmup)
        if late["s"]:  # the window's frames over its time plus that wait
            res["waited_s"] = late["s"]
            res["fps"] = 1 / (1 / res["fps"] + late["s"] / s.frames)
    if kind == "profile":
        res.update(breakdown_ms(timers, clock))
    return res


# -- the per-frame breakdown (a child process) ---------------------------------------------


class Timers:
    """Seconds spent in wrapped calls while ``on``; calls made while off are not counted."""

    def __init__(self):
        self.s = defaultdict(float)
        self.on = False

    def wrap(self, name: str, fn):
        def timed(*a, **kw):
            if not self.on:
                return fn(*a, **kw)
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                self.s[name] += time.perf_counter() - t0

        return timed


def instrument(loop, timers: Timers, warmup: int, end: int) -> dict:
    """Timers around each stage of a lone run's loop (K = 1); on from the first batch the
    policy collects to the hooks at frame ``end`` (the window ``learning_phase`` times)."""
    import sacrl.loops.common as common
    from sacrl.loops.offpolicy.collect import DirectCollector

    lane = loop.lanes[0]
    clock = {}
    collector, base = lane.collector, lane.collector.env.base_env
    act = lane.algo.policy.module  # the acting nn.Module inside the TensorDictModule
    act.forward = timers.wrap("policy_net", act.forward)
    if isinstance(collector, DirectCollector):  # its step holds the policy call
        collector._act = timers.wrap("policy", collector._act)
        collector._step = timers.wrap("env", collector._step)
    else:
        collector._wrapped_policy = timers.wrap("policy", collector._wrapped_policy)
        env = collector.env
        env.step_and_maybe_reset = timers.wrap("env", env.step_and_maybe_reset)
    base._env.step = timers.wrap("gym", base._env.step)
    base._env.reset = timers.wrap("gym", base._env.reset)
    lane.buffer.extend = timers.wrap("buffer_write", lane.buffer.extend)
    lane.sample = timers.wrap("sample", lane.sample)
    loop.group.draw_noise = timers.wrap("noise", loop.group.draw_noise)
    loop.group.update = timers.wrap("update", loop.group.update)
    lane.store = timers.wrap("store", lane.store)
    loop.learn = timers.wrap("learn", loop.learn)

    evaluate = common.evaluate

    def timed_evaluate(*a, **kw):  # the eval env's steps are not the collector's
        on, t0 = timers.on, time.perf_counter()
        timers.on = False
        try:
            return evaluate(*a, **kw)
        finally:
            timers.on = on
            if on:
                timers.s["evaluate"] += time.perf_counter() - t0

    common.evaluate = timed_evaluate
    hooks = timers.wrap("hooks", lane.hooks)

    def timed_hooks(before):
        if lane.counters.frames >= end and timers.on:
            timers.on, clock["end"] = False, time.perf_counter()
        return hooks(before)

    lane.hooks = timed_hooks

    def timed_batch(next_batch):
        if not timers.on and warmup <= lane.counters.frames < end:
            timers.on, clock["start"] = True, time.perf_counter()
            clock["frames"] = end - lane.counters.frames
        t0 = time.perf_counter()
        batch = next_batch()
        if timers.on:
            timers.s["collect"] += time.perf_counter() - t0
        return batch

    if isinstance(collector, DirectCollector):
        next_batch = collector.next_batch
        collector.next_batch = lambda: timed_batch(next_batch)
        clock["collector"] = "DirectCollector"
    else:
        iterator = collector.iterator

        def timed_iterator():
            it = iterator()
            while True:
                yield timed_batch(lambda: next(it))

        collector.iterator = timed_iterator
        clock["collector"] = "torchrl Collector"
    return clock


def breakdown_ms(timers: Timers, clock: dict) -> dict:
    """Milliseconds per learning-phase frame of each stage: its own time, a parent's time
    less the stages timed inside it."""
    frames = clock["frames"]
    t = defaultdict(float, {k: 1000 * v / frames for k, v in timers.s.items()})
    wall = 1000 * (clock["end"] - clock["start"]) / frames
    direct = clock["collector"] == "DirectCollector"  # whose env step holds the policy call
    rows = {
        UPDATE: t["update"],
        "replay sampling": t["sample"],
        "update noise draw": t["noise"],
        "learn, rest (metrics sums)": t["learn"] - t["update"] - t["sample"] - t["noise"],
        "gymnasium step and reset (MuJoCo, the env's own Python)": t["gym"],
        ENV_ROW: t["env"] - t["gym"] - (t["policy"] if direct else 0.0),
        "policy network forward (the acting module)": t["policy_net"],
        "policy call, TensorDictModule in/out": t["policy"] - t["policy_net"],
        "collector tensordict work (carrier, stack, clone)": t["collect"]
        - t["env"]
        - (0.0 if direct else t["policy"]),
        "buffer write": t["buffer_write"],
        "store, rest (episode returns, counters)": t["store"] - t["buffer_write"],
        "evaluation": t["evaluate"],
        "hooks, rest (metrics rows, progress)": t["hooks"] - t["evaluate"],
        "loop, rest": wall - t["collect"] - t["store"] - t["learn"] - t["hooks"],
    }
    return {"frames": frames, "wall_ms_per_frame": wall, "ms_per_frame": rows,
            "collector": clock["collector"]}  # fmt: skip


# -- the benchmark --------------------------------------------------------------------------


def versions() -> dict:
    import importlib.metadata as md

    names = ("torch", "torchrl", "tensordict", "stable_baselines3", "gymnasium", "mujoco")
    return {n: md.version(n) for n in names}


def commit() -> str:
    here = Path(__file__).parent
    sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "src", "bench", "conf"], cwd=here,
                           capture_output=True, text=True)  # fmt: skip
    return sha.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def summarise(env: str, algo: str, runs: dict) -> dict:
    med = {k: statistics.median(r["rate"] for r in v) for k, v in runs.items()}
    row = {"env": env, "algo": algo, "runs": runs, "median": med}
    if set(runs) != set(KINDS) and "profile" not in runs:  # --kinds: each against update-only
        row["over_update"] = {k: v / med["update"] for k, v in med.items() if "update" in med}
        return row
    if "profile" in runs:
        stages = runs["profile"][0]["ms_per_frame"]
        row["ms_per_frame"] = {
            k: statistics.median(r["ms_per_frame"][k] for r in runs["profile"]) for k in stages
        }
        row["wall_ms_per_frame"] = statistics.median(
            r["wall_ms_per_frame"] for r in runs["profile"]
        )
        return row
    row["eval_frames"] = sorted({f for r in runs["sacrl_eval"] for f in r["eval_frames"]})
    row["eval_length_mean"] = [x for r in runs["sacrl_eval"] for x in r["eval_length_mean"]]
    row["off_over_update"] = med["sacrl"] / med["update"]
    row["eval_over_update"] = med["sacrl_eval"] / med["update"]
    row["overlap_over_update"] = med["sacrl_overlap"] / med["update"]
    row["overlap_waited_s"] = [r.get("waited_s", 0.0) for r in runs["sacrl_overlap"]]
    row["sacrl_over_sb3"] = med["sacrl"] / med["sb3"]
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", nargs="+", default=["reacher", "ant"])
    p.add_argument("--algos", nargs="+", default=["sac", "td3"])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--warmup", type=int, default=1000)
    p.add_argument("--frames", type=int, default=2500, help="learning frames, k x 2,500")
    p.add_argument("--sb3-frames", type=int, default=1000, help="SB3's learning frames")
    p.add_argument("--updates", type=int, default=500, help="timed updates of update-only")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--profile", action="store_true", help="the per-frame breakdown instead")
    p.add_argument("--kinds", nargs="+", choices=[*KINDS, LAG, TORCHRL], help="these kinds only")
    p.add_argument("--note", default="", help="what else ran on the host")
    p.add_argument("--name", default=None, help="end_to_end, or end_to_end_profile")
    p.add_argument("--before-repeat", help="a shell command run before each repeat")
    p.add_argument("--after-repeat", help="a shell command run after each repeat")
    p.add_argument("--log", help="also append every measurement to this JSON-lines file")
    p.add_argument("--from-log", help="no measurements: the results of a --log file")
    p.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(run_window(*args.child, args)))
        return
    args.name = args.name or ("end_to_end_profile" if args.profile else "end_to_end")
    kinds = ("update", "profile") if args.profile else tuple(args.kinds or KINDS)
    if args.from_log:  # a run cut short: its results so far
        meta, *records = [json.loads(line) for line in open(args.from_log)]
    else:
        meta = {"host": host(), "commit": commit(), "versions": versions(), "start": time.time()}
        meta["command"] = "python bench/end_to_end.py " + shlex.join(sys.argv[1:])
        meta.update(before_repeat=args.before_repeat, after_repeat=args.after_repeat)
        records = measure_all(kinds, meta, args)
        meta["end"] = time.time()
    meta.setdefault("end", records[-1]["t"] if records else time.time())
    meta["loadavg_end"] = open("/proc/loadavg").read()
    runs = {(e, a): {k: [] for k in kinds} for e in args.envs for a in args.algos}
    for rec in records:
        if rec["kind"] != "window":
            runs[rec["env"], rec["algo"]][rec["kind"]].append(rec)
    rows = [summarise(e, a, v) for (e, a), v in runs.items() if all(v.values())]
    meta["windows"] = [r for r in records if r["kind"] == "window"]
    write(rows, meta, args)


def measure_all(kinds: tuple, meta: dict, args) -> list[dict]:
    """Every measurement, repeat by repeat; each repeat between ``--before-repeat`` and
    ``--after-repeat`` (e.g. pause what else runs on the host, and let it go on after)."""
    log = open(args.log, "w") if args.log else None
    records = []

    def keep(rec: dict) -> None:
        records.append({**rec, "t": time.time()})
        if log:
            print(json.dumps(records[-1]), file=log, flush=True)

    if log:
        print(json.dumps(meta), file=log, flush=True)
    for r in range(args.repeats):
        if args.before_repeat:
            subprocess.run(args.before_repeat, shell=True, check=True)
        start = time.time()
        try:
            for env in args.envs:
                for algo in args.algos:
                    n = r % len(kinds)
                    for kind in kinds[n:] + kinds[:n]:
                        res = measure(kind, env, algo, args)
                        keep({"repeat": r, "env": env, "algo": algo, "kind": kind, **res})
                        print(f"repeat {r} {env} {algo} {kind}: {res['rate']:.1f}/s "
                              f"({res['process_s']:.1f} s)", flush=True)  # fmt: skip
        finally:
            keep(
                {
                    "repeat": r,
                    "kind": "window",
                    "start": start,
                    "minutes": (time.time() - start) / 60,
                }
            )
            if args.after_repeat:
                subprocess.run(args.after_repeat, shell=True, check=True)
    return records


def write(rows: list[dict], meta: dict, args) -> None:
    if args.from_log:
        meta["summarised_by"] = "python bench/end_to_end.py " + shlex.join(sys.argv[1:])
    meta.update(
        threads=args.threads,
        warmup=args.warmup,
        frames=args.frames,
        sb3_frames=args.sb3_frames,
        updates=args.updates,
        repeats=args.repeats,
        note=args.note,
        date=time.strftime("%Y-%m-%d %H:%M", time.localtime(meta["start"])),
        minutes=(meta["end"] - meta["start"]) / 60,
    )
    h = meta["host"]
    lines = [
        f"Host: {h['cpu']}, {h['cores']} cores; torch threads {args.threads} in every measured "
        f"process (SB3 too); commit {meta['commit']}; {meta['date']}, "
        f"{meta['minutes']:.1f} min. Beside it: {args.note or 'not recorded'}.",
        "",
        *windows(meta),
        f"Each cell: median of {counts(rows)} fresh processes, the kinds rotated each repeat. "
        "Batch 256, each algo's default networks (sac 256-256, td3 400-300), one update per "
        f"frame. update-only: {args.updates} timed updates on a random batch "
        f"(bench/update_rate.py). sacrl: {args.warmup} random frames, then {args.frames} "
        "learning frames; frames/s over the learning phase (between the metrics rows at "
        f"frames {args.warmup} and {args.warmup + args.frames}: bench/throughput.py's "
        "learning-phase rate, not a marginal rate).",
        "",
    ]
    if args.profile:
        lines += profile_table(rows, args)
    elif set(args.kinds or KINDS) != set(KINDS):
        lines += kinds_table(rows, args.kinds)
    else:
        lines += rate_table(rows, args)
    write_results(args.name, meta, rows, lines)


def windows(meta: dict) -> list[str]:
    """One line on the windows the repeats ran in, when they ran between hooks."""
    if not meta.get("windows") or not meta.get("before_repeat"):
        return []
    spans = ", ".join(f"{w['minutes']:.1f}" for w in meta["windows"])
    return [
        f"Each repeat in its own window, between `{meta['before_repeat']}` and "
        f"`{meta['after_repeat']}`: windows of {spans} min.",
        "",
    ]


def counts(rows: list[dict]) -> str:
    n = sorted({len(v) for r in rows for v in r["runs"].values()})
    return f"{n[0]}" if len(n) == 1 else f"{n[0]} to {n[-1]}"


def rate_table(rows: list[dict], args) -> list[str]:
    lines = [
        "Default eval: 10 deterministic episodes every 2,500 frames on the eval env, as a "
        f"default run does; the {args.frames}-frame window holds the schedule's share "
        "(listed below), the run stops at the window's end. SB3: the same warm-up, then "
        f"{args.sb3_frames} learning frames (its rate from the end of the warm-up to the end "
        "of learn()), no evaluation.",
        "",
        "| env | algo | update-only (updates/s) | sacrl, eval off (frames/s) | sacrl, default "
        "eval (frames/s) | sacrl, default eval, eval_overlap (frames/s) | SB3, eval off "
        "(frames/s) | eval off / update (>= 0.9) | default eval / update (>= 0.8) | eval_overlap "
        "/ update (>= 0.8) | sacrl / SB3 (>= 1.5) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        m = r["median"]
        marks = {k: "" if r[k] >= t else " (below)" for k, t in TARGETS.items()}
        lines.append(
            f"| {r['env']} | {r['algo']} | {m['update']:.1f} | {m['sacrl']:.1f} | "
            f"{m['sacrl_eval']:.1f} | {m['sacrl_overlap']:.1f} | {m['sb3']:.1f} | "
            f"{r['off_over_update']:.2f}{marks['off_over_update']} | "
            f"{r['eval_over_update']:.2f}{marks['eval_over_update']} | "
            f"{r['overlap_over_update']:.2f}{marks['overlap_over_update']} | "
            f"{r['sacrl_over_sb3']:.2f}x{marks['sacrl_over_sb3']} |"
        )
    lines += [
        "",
        "Milliseconds per frame (1 / median rate) and what the loop adds to the update:",
        "",
    ]
    lines += [
        "| env | algo | update-only | eval off | eval off - update | default eval | "
        "default eval - update | eval_overlap | eval_overlap - update | SB3 |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ms = {k: 1000 / v for k, v in r["median"].items()}
        lines.append(
            f"| {r['env']} | {r['algo']} | {ms['update']:.2f} | {ms['sacrl']:.2f} | "
            f"{ms['sacrl'] - ms['update']:.2f} | {ms['sacrl_eval']:.2f} | "
            f"{ms['sacrl_eval'] - ms['update']:.2f} | {ms['sacrl_overlap']:.2f} | "
            f"{ms['sacrl_overlap'] - ms['update']:.2f} | {ms['sb3']:.2f} |"
        )
    lines += ["", "Every run, in repeat order (the median's spread):", ""]
    lines += ["| env | algo | " + " | ".join(KINDS) + " |", "|---|---" + "|---" * len(KINDS) + "|"]
    for r in rows:
        cells = [", ".join(f"{x['rate']:.1f}" for x in r["runs"][k]) for k in KINDS]
        lines.append(f"| {r['env']} | {r['algo']} | " + " | ".join(cells) + " |")
    lines += ["", "Evaluations inside the timed window:", ""]
    for r in rows:
        lengths = ", ".join(f"{x:.0f}" for x in r["eval_length_mean"])
        lines.append(
            f"- {r['env']} {r['algo']}: at frame {', '.join(map(str, r['eval_frames']))}; "
            f"mean episode length per run {lengths}; the evaluation's cost per frame "
            f"{1000 / r['median']['sacrl_eval'] - 1000 / r['median']['sacrl']:.2f} ms "
            "(1 / rate, default eval less eval off); with eval_overlap, "
            f"{1000 / r['median']['sacrl_overlap'] - 1000 / r['median']['sacrl']:.2f} ms, "
            "waiting at the window's end for evaluations still out "
            f"{', '.join(f'{w:.2f}' for w in r['overlap_waited_s'])} s per run"
        )
    return lines


def kinds_table(rows: list[dict], kinds: list[str]) -> list[str]:
    """``--kinds``: each kind's median rate, its ratio to update-only, and sacrl's to SB3's
    and to sacrl with TorchRL's Collector where those ran."""
    pairs = [(k, "update") for k in kinds if k != "update"]
    pairs += [("sacrl", b) for b in ("sb3", TORCHRL) if "sacrl" in kinds and b in kinds]
    out = [
        "| env | algo | "
        + " | ".join(kinds)
        + " | "
        + " | ".join(f"{a} / {b}" for a, b in pairs)
        + " |"
    ]
    out.append("|---|---" + "|---" * (len(kinds) + len(pairs)) + "|")
    for r in rows:
        m = r["median"]
        rates = " | ".join(f"{m[k]:.1f}" for k in kinds)
        ratios = " | ".join(f"{m[a] / m[b]:.2f}" if a in m and b in m else "" for a, b in pairs)
        out.append(f"| {r['env']} | {r['algo']} | {rates} | {ratios} |")
    out += ["", "Every run, in repeat order:", ""]
    out += ["| env | algo | " + " | ".join(kinds) + " |", "|---|---" + "|---" * len(kinds) + "|"]
    for r in rows:
        cells = [", ".join(f"{x['rate']:.1f}" for x in r["runs"][k]) for k in kinds]
        out.append(f"| {r['env']} | {r['algo']} | " + " | ".join(cells) + " |")
    return out


def profile_table(rows: list[dict], args) -> list[str]:
    head = " | ".join(f"{r['env']} {r['algo']}" for r in rows)
    out = [
        "## Where a learning-phase frame goes (ms per frame)",
        "",
        "Instrumented runs (perf_counter around every stage) with the default-eval settings, "
        f"over the same {args.frames}-frame window; each stage's median over the runs. A "
        "stage's own time: a 'rest' row is its parent's time less the stages listed above it.",
        "",
        f"| stage | {head} |",
        "|---" * (len(rows) + 1) + "|",
    ]
    for stage in rows[0]["ms_per_frame"]:
        cells = " | ".join(f"{r['ms_per_frame'][stage]:.3f}" for r in rows)
        out.append(f"| {stage} | {cells} |")
    cells = " | ".join(f"**{r['wall_ms_per_frame']:.3f}**" for r in rows)
    out.append(f"| **total (wall)** | {cells} |")
    outside = [r["wall_ms_per_frame"] - r["ms_per_frame"][UPDATE] for r in rows]
    out.append(f"| outside the update | {' | '.join(f'{x:.3f}' for x in outside)} |")
    evals = [x - r["ms_per_frame"]["evaluation"] for x, r in zip(outside, rows, strict=True)]
    out.append(f"| outside the update and evaluation | {' | '.join(f'{x:.3f}' for x in evals)} |")
    ref = " | ".join(f"{1000 / r['median']['update']:.3f}" for r in rows)
    out.append(f"| update-only, 1 / its rate (same window) | {ref} |")
    per_step = []
    for r in rows:  # the window's evaluation: eval_episodes episodes of the logged mean length
        steps = EVAL_EPISODES * statistics.median(
            x for p in r["runs"]["profile"] for x in p["eval_length_mean"]
        )
        per_step.append(r["ms_per_frame"]["evaluation"] * args.frames / steps)
    cells = " | ".join(f"{x:.3f}" for x in per_step)
    out.append(f"| evaluation, ms per evaluation step | {cells} |")
    return out


if __name__ == "__main__":
    main()
