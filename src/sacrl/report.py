"""``python -m sacrl.report <folder> [<folder> ...]``: one report over run folders.

Finds every run folder below the given folders, groups finished runs by their config
except the seed, and writes ``report.md``, ``report.html`` and PNG plots: evaluation
return against env frames and against wall time (mean over seeds, 95% bootstrap band),
a final-performance table (mean, std, IQM with 5+ seeds, 95% CI, seeds, frames), the
env's own evaluation keys (success, highest stair step...), env switches (the drop and
the frames to recover 90% of the pre-switch return), and every run left out and why.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sacrl.reporting import plots
from sacrl.reporting.document import Document
from sacrl.reporting.runs import (
    RETURN,
    DuplicateSeedError,
    Run,
    check_seeds,
    find_runs,
    group_runs,
)
from sacrl.reporting.tables import BEST_RULE, extra_table, final_table, switch_table


def make_report(folders: list[str | Path], out: str | Path) -> dict:
    """Write the report of ``folders`` into ``out``; returns what it computed."""
    runs = find_runs(folders)
    if not runs:
        raise FileNotFoundError(f"no run folders under {', '.join(map(str, folders))}")
    done = [r for r in runs if r.problem() is None]
    left_out = [r for r in runs if r.problem() is not None]
    groups, shared = group_runs(done)
    check_seeds(groups)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = Document("sacrl report")
    doc.text(
        f"{len(runs)} run folders under {', '.join(map(str, folders))}: "
        f"{len(done)} finished in {len(groups)} groups, {len(left_out)} left out."
    )
    if shared:
        doc.text("Overrides shared by every group: " + " ".join(shared))
    record: dict = {"groups": [], "left_out": [], "switches": []}
    if groups:
        head, rows, record["groups"] = final_table(groups)
        doc.heading("Final evaluation return")
        doc.text(
            "The last evaluation of each run (deterministic policy); mean and std over "
            "seeds (std with ddof=1), IQM with 5 or more seeds, 95% bootstrap interval."
        )
        doc.table(head, rows)
        s_head, s_rows, marks = switch_table(groups)
        doc.text(plots.CAPTION)
        for x, name in (("frames", "return_frames.png"), ("wall_s", "return_wall.png")):
            if plots.plot(groups, RETURN, x, out / name, marks, "evaluation return"):
                doc.image(name, f"evaluation return against {x}")
        extra = extra_table(groups)
        if extra:
            doc.heading("Env evaluation keys")
            doc.text(f"final: the mean over seeds of each run's last evaluation; {BEST_RULE}")
            doc.table(*extra)
            keys = dict.fromkeys(head.split(" (")[0] for head in extra[0][1:])  # final, best
            for key in keys:
                name = "eval_" + key.split("/", 1)[1] + ".png"
                if plots.plot(groups, key, "frames", out / name, marks):
                    doc.image(name, key)
        if s_rows:
            doc.heading("Env switches")
            doc.text("Dashed lines on the return plot mark the switch (median over seeds).")
            doc.table(s_head, s_rows)
            record["switches"] = [dict(zip(s_head, row, strict=True)) for row in s_rows]
    if left_out:
        record["left_out"] = left_out_section(doc, left_out)
    doc.write(out)
    (out / "report.json").write_text(json.dumps(record, indent=1, default=str))
    return record


def left_out_section(doc: Document, left_out: list[Run]) -> list[dict]:
    """The runs the statistics leave out, each with its category (failed, interrupted,
    diverged, unfinished, not started, no evaluation) and why."""
    doc.heading("Runs left out")
    rows = [[str(r.path), r.algo, r.env, str(r.seed), *r.verdict()] for r in left_out]
    doc.table(["run", "algo", "env", "seed", "category", "why"], rows)
    return [{"run": row[0], "category": row[4], "why": row[5]} for row in rows]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sacrl.report", description=__doc__.split("\n")[0])
    p.add_argument("folders", nargs="+", help="run folders, or folders holding them (a grid)")
    p.add_argument(
        "--out", help="where report.md/html and the plots go (default: the first folder)"
    )
    args = p.parse_args(argv)
    out = Path(args.out or args.folders[0])
    try:
        record = make_report(args.folders, out)
    except (FileNotFoundError, DuplicateSeedError) as err:
        print(f"sacrl.report: error: {err}", file=sys.stderr)
        return 2
    print(
        f"sacrl.report: {len(record['groups'])} groups, {len(record['left_out'])} runs "
        f"left out; wrote {out / 'report.md'} and {out / 'report.html'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
