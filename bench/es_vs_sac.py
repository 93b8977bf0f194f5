"""Report 004's comparison at a scale this machine can run: SAC against OpenAI-ES on the
stairs and on plain Ant, by env frames and by wall time.

Per env and seed, two sacrl runs with report 004's presets (``+experiment=stairs_sac`` and
``+experiment=stairs_es``, ``env=ant`` for plain Ant), one torch thread and one ES worker
each, one run at a time:
  sac  ``--sac-frames`` env frames (5k random ones first), evaluated every 5k frames
  es   ``--es-frames`` env frames (a population of 256 episodes is up to 256k frames, so at
       SAC's frame budget ES has not finished one generation), evaluated every generation
Both evaluate 5 deterministic episodes. The table gives each method's evaluation at the
largest frame count both reached and at the end of its budget, with wall times; the plot
shows return (and, on the stairs, the highest step reached) against frames (log scale) and
against wall time.

Runs are ordinary sacrl run folders under outputs/es_vs_sac/ (outside git) with checkpoints:
a later call resumes unfinished runs, so the benchmark can span sessions.

    python bench/es_vs_sac.py --sac-frames 25000 --es-frames 1000000 --seeds 0 1
    python bench/es_vs_sac.py --sac-frames 25000 --es-frames 1000000 --seeds 0 1 --summary
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RUNS = Path(__import__("os").environ.get("SACRL_ES_VS_SAC_RUNS", REPO / "outputs" / "es_vs_sac"))
RESULTS = REPO / "bench" / "results"
ENVS = ("stairs", "ant")
ALGOS = ("sac", "es")


def run_dir(algo: str, env: str, seed: int, frames: int) -> Path:
    return RUNS / f"{algo}_{env}_{frames // 1000}k_seed{seed}"


def overrides(algo: str, env: str, seed: int, frames: int) -> list[str]:
    common = [f"seed={seed}", "threads=1", "progress=false", "eval_episodes=5"]
    if env != "stairs":
        common.append(f"env={env}")
    if algo == "sac":
        warmup, every = min(5000, frames // 2), min(5000, frames // 2)  # less for a trial run
        return [
            "+experiment=stairs_sac",
            f"total_frames={frames}",
            f"offpolicy.init_random_frames={warmup}",
            f"eval_every={every}",
            f"ckpt_every={every}",
            *common,
        ]
    return [
        "+experiment=stairs_es",
        f"total_frames={frames}",
        "algo.workers=1",
        "algo.eval_every_generations=1",
        "ckpt_every=100000",
        *common,
    ]


def launch(algo: str, env: str, seed: int, frames: int) -> None:
    path = run_dir(algo, env, seed, frames)
    status = path / "status.json"
    if status.exists() and json.loads(status.read_text())["status"] == "done":
        print(f"{algo} {env} seed {seed}: already done", flush=True)
        return
    if (path / "ckpt" / "last.pt").exists():
        args = [f"resume={path}"]
    else:
        args = [*overrides(algo, env, seed, frames), f"hydra.run.dir={path}"]
    proc = subprocess.run(
        [sys.executable, "-m", "sacrl", *args], cwd=REPO, capture_output=True, text=True
    )
    tail = proc.stderr[-1500:] if proc.returncode else proc.stdout.strip().splitlines()[-1]
    print(f"{algo} {env} seed {seed}: {'ok' if proc.returncode == 0 else 'failed'} {tail}")


def curves(algo: str, env: str, seeds: list[int], frames: int) -> list[list[dict]]:
    """Per seed, the evaluation rows (frames, wall_s, return, stair step) of finished runs."""
    from sacrl.reporting.runs import load_run

    out = []
    for seed in seeds:
        path = run_dir(algo, env, seed, frames)
        if not (path / "metrics.csv").exists():
            continue
        rows = [
            {
                "frames": int(r["frames"]),
                "wall_s": r["wall_s"],
                "return": r["eval/return_mean"],
                "step_max": r.get("eval/stair_step_max"),
            }
            for r in load_run(path).evals
        ]
        if rows:  # a run that has not evaluated yet has no curve
            out.append(rows)
    return out


def at_frames(curve: list[dict], frames: int) -> dict | None:
    """The last evaluation at or before ``frames``."""
    rows = [r for r in curve if r["frames"] <= frames]
    return rows[-1] if rows else None


def mean(values) -> float | None:
    values = [v for v in values if v is not None]
    return statistics.mean(values) if values else None


def summary(seeds: list[int], sac_frames: int, es_frames: int) -> str:
    budget = {"sac": sac_frames, "es": es_frames}
    data = {(a, e): curves(a, e, seeds, budget[a]) for a in ALGOS for e in ENVS}
    lines = [
        "# Report 004 at a small scale: SAC against OpenAI-ES on the stairs and on Ant",
        "",
        f"`python bench/es_vs_sac.py --sac-frames {sac_frames} --es-frames {es_frames} "
        f"--seeds {' '.join(map(str, seeds))}`",
        "",
        "Report 004's presets (`+experiment=stairs_sac`, `+experiment=stairs_es`; `env=ant` "
        "for plain Ant), one torch thread and one ES worker per run, one run at a time, "
        "5 evaluation episodes; means over seeds. `step max`: the highest stair step any "
        "evaluation episode reached (stairs only).",
        "",
        "| env | algo | seeds | eval at frames | return | step max | wall s |",
        "|---|---|---|---|---|---|---|",
    ]
    record = {"sac_frames": sac_frames, "es_frames": es_frames, "seeds": seeds, "rows": []}
    for env in ENVS:
        common = min(
            (min(c[-1]["frames"] for c in data[(a, env)]) for a in ALGOS if data[(a, env)]),
            default=0,
        )
        for algo in ALGOS:
            runs = [c for c in data[(algo, env)] if c]
            if not runs:
                continue
            end = max(r[-1]["frames"] for r in runs)
            for label, frames in (("common", common), ("end", end))[: 1 if end == common else 2]:
                points = [at_frames(c, frames) for c in runs]
                row = {
                    "env": env,
                    "algo": algo,
                    "point": label,
                    "frames": frames,
                    "seeds": len(runs),
                    "evaluated": sum(p is not None for p in points),
                    "return": mean(p and p["return"] for p in points),
                    "step_max": mean(p and p["step_max"] for p in points),
                    "wall_s": mean(p and p["wall_s"] for p in points),
                }
                record["rows"].append(row)
                lines.append(
                    f"| {env} | {algo} | {row['evaluated']}/{row['seeds']} | {frames} | "
                    f"{_f(row['return'])} | {_f(row['step_max'], 1)} | {_f(row['wall_s'])} |"
                )
    text = "\n".join(lines) + "\n"
    RESULTS.mkdir(exist_ok=True)
    record["curves"] = {f"{a}/{e}": c for (a, e), c in data.items()}
    (RESULTS / "es_vs_sac.json").write_text(json.dumps(record, indent=1))
    plot(data, RESULTS / "es_vs_sac.png")
    (RESULTS / "es_vs_sac.md").write_text(text + "\n![curves](es_vs_sac.png)\n")
    return text


def plot(data: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("stairs", "return"), ("stairs", "step_max"), ("ant", "return")]
    fig, axes = plt.subplots(len(panels), 2, figsize=(10, 3.2 * len(panels)), squeeze=False)
    colors = {"sac": "tab:blue", "es": "tab:orange"}
    for i, (env, key) in enumerate(panels):
        for j, x in enumerate(("frames", "wall_s")):
            ax = axes[i][j]
            for algo in ALGOS:
                for k, curve in enumerate(data[(algo, env)]):
                    pts = [(r[x], r[key]) for r in curve if r[key] is not None]
                    if pts:
                        xs, ys = zip(*pts, strict=True)
                        ax.plot(xs, ys, "o-", ms=3, color=colors[algo], alpha=0.8,
                                label=algo if k == 0 else None)  # fmt: skip
            if x == "frames":
                ax.set_xscale("log")
            ax.set_xlabel("env frames (log)" if x == "frames" else "wall time (s)")
            ax.set_ylabel(f"{env}: {'eval return' if key == 'return' else 'highest step'}")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)


def _f(v, digits: int = 0) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sac-frames", type=int, default=25_000)
    p.add_argument("--es-frames", type=int, default=1_000_000)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--summary", action="store_true")
    args = p.parse_args()
    if not args.summary:
        budget = {"sac": args.sac_frames, "es": args.es_frames}
        for env in ENVS:
            for seed in args.seeds:
                for algo in ALGOS:
                    launch(algo, env, seed, budget[algo])
    print(summary(args.seeds, args.sac_frames, args.es_frames))


if __name__ == "__main__":
    main()
