"""``python -m sacrl.report <folder> [<folder> ...]``: one report over run folders.

Finds every run folder below the given folders, groups finished runs by their config
except the seed, and writes ``report.md``, ``report.html`` and PNG plots (mean over seeds
with a band: the 95% bootstrap interval with 5+ seeds, else their range): evaluation return
and the training episodes' return against env frames (``--x episodes``: training
episodes), evaluation return against wall time; a final-performance table (mean, std, IQM
with 5+ seeds, interval, seeds, frames); IQM and mean with stratified-bootstrap intervals,
probabilities of improvement and a performance profile (``reporting.aggregate``); the env's
own evaluation keys (success, highest stair step...), the groups side by side at equal
frames and at equal wall time, env switches (the drop, the frames to recover 90% of the
pre-switch return, and the return at equal frames since the switch beside runs that
started switched), and every run left out and why.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sacrl.reporting import aggregate_section, plots
from sacrl.reporting.document import Document
from sacrl.reporting.runs import (
    RETURN,
    TRAIN_RETURN,
    DuplicateSeedError,
    Group,
    Run,
    check_seeds,
    find_runs,
    group_runs,
    supersede,
)
from sacrl.reporting.stats import INTERVAL_RULE
from sacrl.reporting.switch import SINCE, mark_since_switch
from sacrl.reporting.tables import (
    BEST_RULE,
    equal_x_table,
    extra_table,
    final_table,
    since_switch_table,
    since_window_table,
    switch_table,
)

X_AXES = ("frames", "episodes")  # what the curves are drawn against, besides wall time
TRAIN_CAPTION = (
    f"Training episode return ({TRAIN_RETURN}): the mean return of the training episodes "
    "(the exploring policy) that ended since the row before."
)


def make_report(
    folders: list[str | Path],
    out: str | Path,
    x: str = "frames",
    unfinished: bool = False,
    equal: tuple[str, ...] = (),
    latest: bool = False,
) -> dict:
    """Write the report of ``folders`` into ``out``, curves against ``x`` (``frames`` or
    ``episodes``) and wall time; returns what it computed. ``unfinished``: runs that have
    not reached their budget (still running, or stopped) count as they stand. ``equal``:
    metrics columns compared across groups at equal ``x`` and wall time besides the
    evaluation and training returns (such as ``train/torso_spread``). ``latest``: a seed
    that ran more than once in a group counts its latest run, the others are left out as
    superseded (without it, a seed twice is an error)."""
    if x not in X_AXES:
        raise ValueError(f"x must be one of {', '.join(X_AXES)}, not {x!r}")
    runs = find_runs(folders)
    if not runs:
        raise FileNotFoundError(f"no run folders under {', '.join(map(str, folders))}")
    partial = [r for r in runs if unfinished and (r.verdict() or ("",))[0] == "unfinished"]
    done = [r for r in runs if r.problem() is None or r in partial]
    left_out = [r for r in runs if r not in done]
    for key in equal:
        if not any(row.get(key) is not None for r in done for row in r.rows):
            raise KeyError(f"--equal {key}: no run counted here logs a column {key!r}")
    groups, shared = group_runs(done)
    if latest:
        superseded = supersede(groups)
        done = [r for r in done if r not in superseded]
        left_out += superseded
    check_seeds(groups)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = Document("sacrl report")
    counted = f"{len(done) - len(partial)} finished"
    if partial:
        counted += f", {len(partial)} unfinished counted as they stand,"
    doc.text(
        f"{len(runs)} run folders under {', '.join(map(str, folders))}: {counted} in "
        f"{len(groups)} groups, {len(left_out)} left out."
    )
    if partial:
        doc.text(
            "Unfinished runs, counted at their last row: "
            + "; ".join(
                f"{r.path.name} (seed {r.seed}): frame {r.frames} of {r.total_frames}"
                for r in partial
            )  # fmt: skip
            + ". Their final values are their latest, not their budget's."
        )
    if shared:
        doc.text("Overrides shared by every group: " + " ".join(shared))
    record: dict = {"groups": [], "left_out": [], "switches": [], "since_switch": [],
                    "since_windows": [], "equal": []}  # fmt: skip
    record["unfinished"] = [str(r.path) for r in partial]
    if groups:
        record.update(group_sections(doc, groups, out, x, equal))
    if left_out:
        record["left_out"] = left_out_section(doc, left_out)
    doc.write(out)
    (out / "report.json").write_text(json.dumps(record, indent=1, default=str))
    return record


def group_sections(
    doc: Document, groups: list[Group], out: Path, x: str, equal: tuple[str, ...] = ()
) -> dict:
    """The finished groups' tables and plots; returns their records: ``groups``,
    ``switches``, and with a switch ``since_switch`` and ``since_windows``."""
    head, rows, records = final_table(groups)
    doc.heading("Final evaluation return")
    doc.text(
        "The last evaluation of each run (deterministic policy); mean and std over "
        "seeds (std with ddof=1), IQM with 5 or more seeds. " + INTERVAL_RULE
    )
    doc.table(head, rows)
    aggregates = aggregate_section.section(doc, groups, out)
    s_head, s_rows, marks = switch_table(groups)
    curve_plots(doc, groups, out, x, marks)
    extra = extra_table(groups)
    if extra:
        doc.heading("Env evaluation keys")
        doc.text(f"final: the mean over seeds of each run's last evaluation; {BEST_RULE}")
        doc.table(*extra)
        keys = dict.fromkeys(head.split(" (")[0] for head in extra[0][1:])  # final, best
        for key in keys:
            name = "eval_" + key.split("/", 1)[1] + ".png"
            if plots.plot(groups, key, x, out / name, marks):
                doc.image(name, f"{key} against {plots.X_LABELS[x]}")
    if not s_rows:
        return {"groups": records, "equal": equal_section(doc, groups, x, equal), **aggregates}
    doc.heading("Env switches")
    doc.text("Dashed lines on the return plots mark the switch (median over seeds).")
    doc.table(s_head, s_rows)
    switches = [dict(zip(s_head, row, strict=True)) for row in s_rows]
    return {
        "groups": records,
        "switches": switches,
        **since_section(doc, groups, out),
        **aggregates,
    }


def equal_section(
    doc: Document, groups: list[Group], x: str, keys: tuple[str, ...] = ()
) -> list[dict]:
    """The groups side by side at equal ``x`` and at equal wall time (the comparison of
    methods that spend frames at different rates, such as SAC and ES), for the evaluation
    return, the training episodes' return and ``keys``: the tables that have a shared
    range."""
    named = {RETURN: "evaluation return", TRAIN_RETURN: "training episode return"}
    named.update({key: key for key in keys if key not in named})
    found = []
    for key, name in named.items():
        for axis in (x, "wall_s"):
            table = equal_x_table(groups, key, axis)
            if table is not None:
                found.append((name, axis, table))
    if not found:
        return []
    doc.heading("Groups at equal " + " and at equal ".join(dict.fromkeys(
        plots.X_LABELS[axis].split(" (")[0] for _, axis, _ in found)))  # fmt: skip
    doc.text(
        "At each point, every seed's latest value at or before it (what the run had by "
        "then), then the mean over the group's seeds [interval as in the final table] (seeds); the "
        "points are spread over the range every seed of every group has. Wall time is each "
        "run's own (its machine's load included: see the run's record of what else ran)."
    )
    records = []
    for name, axis, (head, rows, recs) in found:
        doc.text(f"{name} at equal {plots.X_LABELS[axis]}:")
        doc.table(head, rows)
        records += recs
    return records


def since_section(doc: Document, groups: list[Group], out: Path) -> dict:
    """Switched runs beside runs that started in the switched configuration: the return
    against the frames since the switch (since the start for a run without one), at points
    (``since_switch``) and over windows (``since_windows``)."""
    if not mark_since_switch([r for g in groups for r in g.runs]):
        return {}
    table = since_switch_table(groups)
    if table is None:
        return {}
    doc.text(
        "At equal frames in the final configuration (frames since the switch; a run that "
        "never switched, such as one with the leg disabled from the start: since its "
        "start): evaluation return, mean over seeds [interval as in the final table] (seeds)."
    )
    doc.table(*table[:2])
    windows = since_window_table(groups)
    doc.text(
        "Over windows of frames since the switch: each seed's mean evaluation return over "
        "its evaluations in the window, then the mean over seeds [interval] "
        "(seeds)."
    )
    doc.table(*windows[:2])
    name = "return_since_switch.png"
    if plots.plot(groups, RETURN, SINCE, out / name, None, "evaluation return"):
        doc.image(name, "evaluation return against frames since the switch")
    return {"since_switch": table[2], "since_windows": windows[2]}


def curve_plots(doc: Document, groups: list[Group], out: Path, x: str, marks: dict) -> None:
    """Evaluation return against ``x``, the training episodes' return beside it (when the
    runs log it), and evaluation return against wall time."""
    doc.text(plots.CAPTION)
    curves = (
        (RETURN, x, f"return_{x}.png", "evaluation return"),
        (TRAIN_RETURN, x, f"train_return_{x}.png", "training episode return"),
        (RETURN, "wall_s", "return_wall.png", "evaluation return"),
    )
    for key, axis, name, label in curves:
        if plots.plot(groups, key, axis, out / name, marks, label):
            doc.image(name, f"{label} against {plots.X_LABELS[axis]}")
            if key == TRAIN_RETURN:
                doc.text(TRAIN_CAPTION)


def left_out_section(doc: Document, left_out: list[Run]) -> list[dict]:
    """The runs the statistics leave out, each with its category (failed, interrupted,
    diverged, unfinished, not started, no evaluation) and why."""
    doc.heading("Runs left out")
    rows = [[str(r.path), r.algo, r.env, str(r.seed), *r.verdict()] for r in left_out]
    doc.table(["run", "algo", "env", "seed", "category", "why"], rows)
    return [{"run": row[0], "category": row[4], "why": row[5]} for row in rows]


OPTIONS = ("out", "x", "unfinished", "equal", "latest")  # key=value, as sacrl and sacrl.evaluate


def as_flags(argv: list[str]) -> list[str]:
    """sacrl's argument style (``out=report latest=true equal=[a,b]``) as this parser's flags;
    a folder whose name holds ``=`` (a grid job's, ``algo=td3,seed=1``) stays a folder."""
    flags = []
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep or key not in OPTIONS:
            flags.append(arg)
        elif key in ("unfinished", "latest"):
            if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise SystemExit(f"sacrl.report: error: {arg} is invalid: true or false")
            flags += [f"--{key}"] if value.lower() in ("true", "1", "yes") else []
        elif key == "equal":
            flags += ["--equal", *value.strip("[]").split(",")]
        else:
            flags += [f"--{key}", value]
    return flags


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m sacrl.report",
        description=__doc__.split("\n")[0],
        epilog="Options also as key=value, sacrl's style: out=report x=episodes latest=true "
        "unfinished=true equal=[train/torso_spread]",
    )
    p.add_argument("folders", nargs="+", help="run folders, or folders holding them (a grid)")
    p.add_argument(
        "--out", help="where report.md/html and the plots go (default: the first folder)"
    )
    p.add_argument(
        "--x",
        choices=X_AXES,
        default="frames",
        help="draw the curves against env frames or training episodes (default: frames)",
    )
    p.add_argument(
        "--unfinished",
        action="store_true",
        help="count runs that have not reached their budget (still running, or stopped) "
        "as they stand, instead of leaving them out",
    )
    p.add_argument(
        "--equal",
        nargs="+",
        default=[],
        metavar="KEY",
        help="metrics columns to compare across groups at equal frames and wall time, "
        "besides the returns (for example train/torso_spread); after the folders",
    )
    p.add_argument(
        "--latest",
        action="store_true",
        help="a seed that ran more than once (the same command run twice) counts its latest "
        "run (the last started); the earlier ones are listed as superseded",
    )
    args = p.parse_args(as_flags(sys.argv[1:] if argv is None else argv))
    out = Path(args.out or args.folders[0])
    try:
        record = make_report(args.folders, out, args.x, args.unfinished, tuple(args.equal),
                             args.latest)  # fmt: skip
    except (FileNotFoundError, DuplicateSeedError, KeyError) as err:
        message = err.args[0] if isinstance(err, KeyError) else err
        print(f"sacrl.report: error: {message}", file=sys.stderr)
        return 2
    print(
        f"sacrl.report: {len(record['groups'])} groups, {len(record['left_out'])} runs "
        f"left out; wrote {out / 'report.md'} and {out / 'report.html'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
