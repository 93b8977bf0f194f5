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
import html
import json
import statistics
import sys
from pathlib import Path

from sacrl.reporting import plots, stats
from sacrl.reporting.runs import (
    RETURN,
    DuplicateSeedError,
    Group,
    Run,
    check_seeds,
    find_runs,
    group_runs,
)
from sacrl.reporting.switch import RECOVERED, find_switch


def _fmt(value, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def final_value(run: Run, key: str = RETURN) -> float | None:
    values = [r[key] for r in run.evals if r.get(key) is not None]
    return values[-1] if values else None


def final_table(groups: list[Group]) -> tuple[list[str], list[list[str]], list[dict]]:
    head = ["group", "mean", "std", "IQM", "95% CI", "seeds", "frames"]
    rows, records = [], []
    for g in groups:
        s = stats.summary([final_value(r) for r in g.runs])
        frames = sorted({int(r.evals[-1]["frames"]) for r in g.runs})
        rows.append(
            [
                g.label,
                _fmt(s["mean"]),
                _fmt(s["std"]),
                _fmt(s["iqm"]),
                f"[{s['ci_low']:.2f}, {s['ci_high']:.2f}]",
                str(s["n"]),
                "/".join(str(f) for f in frames),
            ]
        )
        records.append(
            {
                "group": g.label,
                **s,
                "frames": frames,
                "seeds": g.seeds,
                "runs": [str(r.path) for r in g.runs],
            }
        )
    return head, rows, records


def extra_table(groups: list[Group]) -> tuple[list[str], list[list[str]]] | None:
    keys = []
    for g in groups:
        for r in g.runs:
            keys += [k for k in r.extra_eval_keys() if k not in keys]
    if not keys:
        return None
    head = ["group"] + [f"{k} (final)" for k in keys] + [f"{k} (best eval)" for k in keys]
    rows = []
    for g in groups:
        finals, bests = [], []
        for k in keys:
            last = [v for v in (final_value(r, k) for r in g.runs) if v is not None]
            every = [row[k] for r in g.runs for row in r.evals if row.get(k) is not None]
            finals.append(_fmt(statistics.mean(last)) if last else "-")
            bests.append(_fmt(max(every)) if every else "-")
        rows.append([g.label, *finals, *bests])
    return head, rows


def switch_table(groups: list[Group]):
    head = [
        "group",
        "seed",
        "switch at frame",
        "return before",
        "return after",
        "drop",
        f"frames to {RECOVERED:.0%} of before",
    ]
    rows, marks = [], {}
    for g in groups:
        found = [(r, find_switch(r)) for r in g.runs]
        found = [(r, s) for r, s in found if s is not None]
        if found:
            marks[g.label] = statistics.median(s.frames for _, s in found)
        for r, s in found:
            rec = "not recovered" if s.recovery_frames is None else str(s.recovery_frames)
            rows.append(
                [
                    g.label,
                    str(r.seed),
                    str(s.frames),
                    _fmt(s.before),
                    _fmt(s.after),
                    _fmt(s.drop),
                    rec,
                ]
            )
    return (head, rows, marks) if rows else (None, None, marks)


def md_table(head: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return out + ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]


def html_table(head: list[str], rows: list[list[str]]) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><tr>{th}</tr>{trs}</table>"


class Document:
    """The report's sections, written out as Markdown and as one HTML page."""

    def __init__(self, title: str):
        self.md = [f"# {title}", ""]
        self.html = [f"<h1>{html.escape(title)}</h1>"]

    def heading(self, text: str) -> None:
        self.md += [f"## {text}", ""]
        self.html.append(f"<h2>{html.escape(text)}</h2>")

    def text(self, text: str) -> None:
        self.md += [text, ""]
        self.html.append(f"<p>{html.escape(text)}</p>")

    def table(self, head, rows) -> None:
        self.md += md_table(head, rows) + [""]
        self.html.append(html_table(head, rows))

    def image(self, name: str, alt: str) -> None:
        self.md += [f"![{alt}]({name})", ""]
        self.html.append(f'<img src="{html.escape(name)}" alt="{html.escape(alt)}">')

    def write(self, out: Path) -> None:
        (out / "report.md").write_text("\n".join(self.md))
        style = "body{font-family:sans-serif;max-width:60em;margin:auto}td,th{padding:2px 8px}"
        page = f"<!doctype html><meta charset=utf-8><style>{style}</style>" + "".join(self.html)
        (out / "report.html").write_text(page)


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
        for x, name in (("frames", "return_frames.png"), ("wall_s", "return_wall.png")):
            if plots.plot(groups, RETURN, x, out / name, marks, "evaluation return"):
                doc.image(name, f"evaluation return against {x}")
        extra = extra_table(groups)
        if extra:
            doc.heading("Env evaluation keys")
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
        doc.heading("Runs left out")
        rows = [[str(r.path), r.algo, r.env, str(r.seed), r.problem()] for r in left_out]
        doc.table(["run", "algo", "env", "seed", "why"], rows)
        record["left_out"] = [{"run": row[0], "why": row[4]} for row in rows]
    doc.write(out)
    (out / "report.json").write_text(json.dumps(record, indent=1, default=str))
    return record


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
