"""Report 001's comparison at a scale this machine can run: is 4-leg pretraining a head start
once a leg is disabled?

Per seed, two sacrl runs (report 001's presets, SAC, one torch thread each):
  switch   +experiment=ant_4leg_then_3leg: 4 legs for F frames, then leg 1 disabled, F more
  scratch  +experiment=ant_3leg_from_start: leg 1 disabled from the first frame, F frames
The table compares them at the same number of frames on 3 legs, and gives the switch run's
return right before and after the switch and the frames it took to get back to 90% of the
pre-switch return (``sacrl.reporting.switch``).

Runs are ordinary sacrl run folders under outputs/ant_legs/ (outside git) with checkpoints:
a later call resumes unfinished runs (``resume=``), so the benchmark can span sessions.

    python bench/ant_legs.py --frames 150000 --seeds 0 1 --jobs 2   # run / resume, then table
    python bench/ant_legs.py --frames 150000 --seeds 0 1 --summary  # the table only
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUNS = Path(__import__("os").environ.get("SACRL_ANT_LEGS_RUNS", REPO / "outputs" / "ant_legs"))
RESULTS = REPO / "bench" / "results"


def run_dir(kind: str, seed: int, frames: int) -> Path:
    return RUNS / f"{kind}_{frames // 1000}k_seed{seed}"


def overrides(kind: str, seed: int, frames: int, eval_every: int) -> list[str]:
    warmup = min(10_000, frames // 2)  # the preset's 10k, less for a tiny trial run
    common = [
        f"seed={seed}",
        "threads=1",
        f"offpolicy.init_random_frames={warmup}",
        "progress=false",
        f"eval_every={eval_every}",
        "eval_episodes=5",
        f"ckpt_every={eval_every}",
    ]
    if kind == "switch":
        return [
            "+experiment=ant_4leg_then_3leg",
            "env.disable_at.episodes=null",
            f"env.disable_at.frames={frames}",
            f"total_frames={2 * frames}",
            *common,
        ]
    return ["+experiment=ant_3leg_from_start", f"total_frames={frames}", *common]


def launch(job: tuple[str, int], frames: int, eval_every: int) -> str:
    kind, seed = job
    path = run_dir(kind, seed, frames)
    status = path / "status.json"
    if status.exists() and json.loads(status.read_text())["status"] == "done":
        return f"{kind} seed {seed}: already done"
    if (path / "ckpt" / "last.pt").exists():
        args = [f"resume={path}"]
    else:
        args = [*overrides(kind, seed, frames, eval_every), f"hydra.run.dir={path}"]
    proc = subprocess.run(
        [sys.executable, "-m", "sacrl", *args], cwd=REPO, capture_output=True, text=True
    )
    tail = proc.stderr[-1500:] if proc.returncode else proc.stdout.strip().splitlines()[-2]
    msg = f"{kind} seed {seed}: {'ok' if proc.returncode == 0 else 'failed'} {tail}"
    print(msg, flush=True)
    return msg


def three_leg_curve(path: Path, offset: int) -> dict[int, float]:
    """Evaluation return on 3 legs by frames spent on 3 legs (the post-switch evaluation at
    the switch frame counts as 0)."""
    from sacrl.reporting.runs import load_run

    run = load_run(path)
    return {
        int(r["frames"]) - offset: r["eval/return_mean"]
        for r in run.evals
        if r.get("working_legs") == 3 and r["frames"] >= offset
    }


def summary(frames: int, seeds: list[int], eval_every: int) -> str:
    from sacrl.reporting.runs import load_run
    from sacrl.reporting.switch import find_switch

    picks = (eval_every, frames // 3, 2 * frames // 3, frames)
    points = sorted({p - p % eval_every for p in picks if p >= eval_every})
    rows, record = [], {"frames": frames, "seeds": seeds, "runs": []}
    for seed in seeds:
        sw_path, sc_path = run_dir("switch", seed, frames), run_dir("scratch", seed, frames)
        if not (sw_path / "metrics.csv").exists() or not (sc_path / "metrics.csv").exists():
            continue
        sw_run = load_run(sw_path)
        sw = find_switch(sw_run)
        after = three_leg_curve(sw_path, sw.frames) if sw else {}
        scratch = three_leg_curve(sc_path, 0)
        rec = {
            "seed": seed,
            "switch_frames": sw.frames if sw else None,
            "before": sw.before if sw else None,
            "after": sw.after if sw else None,
            "recovery_frames": sw.recovery_frames if sw else None,
            "pretrained_on_3_legs": after,
            "scratch_on_3_legs": scratch,
            "finished": [load_run(p).problem() is None for p in (sw_path, sc_path)],
        }
        record["runs"].append(rec)
        rows.append(rec)
    lines = [
        "# Report 001 at a small scale: 4-leg pretraining vs a leg disabled from the start",
        "",
        f"`python bench/ant_legs.py --frames {frames} --seeds {' '.join(map(str, seeds))}` "
        f"(SAC, report 001's presets, {frames} frames on 4 legs then {frames} on 3, against "
        f"{frames} on 3 legs from scratch; evaluation every {eval_every} frames over 5 episodes)",
        "",
        "| seed | return before switch | right after | drop | frames to 90% | "
        + " | ".join(f"3 legs {p / 1000:g}k: pretrained / scratch" for p in points)
        + " |",
        "|---" * (5 + len(points)) + "|",
    ]
    for rec in rows:
        cells = []
        for p in points:
            a, b = rec["pretrained_on_3_legs"].get(p), rec["scratch_on_3_legs"].get(p)
            cells.append(f"{_f(a)} / {_f(b)}")
        drop = None if rec["before"] is None else rec["before"] - rec["after"]
        rec_frames = rec["recovery_frames"]
        lines.append(
            f"| {rec['seed']} | {_f(rec['before'])} | {_f(rec['after'])} | {_f(drop)} | "
            f"{'not recovered' if rec_frames is None else rec_frames} | " + " | ".join(cells) + " |"
        )
    if rows:
        finals = [
            (r["pretrained_on_3_legs"].get(frames), r["scratch_on_3_legs"].get(frames))
            for r in rows
        ]
        finals = [f for f in finals if None not in f]
        if finals:
            lines += [
                "",
                f"Mean final return on 3 legs over {len(finals)} seeds: pretrained "
                f"{statistics.mean(a for a, _ in finals):.0f}, scratch "
                f"{statistics.mean(b for _, b in finals):.0f}.",
            ]
    text = "\n".join(lines) + "\n"
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "ant_legs.md").write_text(text)
    (RESULTS / "ant_legs.json").write_text(json.dumps(record, indent=1, default=str))
    return text


def _f(v) -> str:
    return "-" if v is None else f"{v:.0f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=150_000)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--eval-every", type=int, default=10_000)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--summary", action="store_true")
    args = p.parse_args()
    if not args.summary:
        jobs = [(k, s) for s in args.seeds for k in ("switch", "scratch")]
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda j: launch(j, args.frames, args.eval_every), jobs))
    print(summary(args.frames, args.seeds, args.eval_every))


if __name__ == "__main__":
    main()
