"""The offline wandb run, read back from its own transaction log (``run-<id>.wandb``).

wandb offers no reader of an offline run (``wandb.Api`` needs the server; the Python
``datastore`` module is gone since wandb-core), so ``wandb_records`` parses the file as wandb
writes it: a 7-byte header (``:W&B``, magic, version), then LevelDB-log records in 32 KiB
blocks (crc32c, 2-byte length, type; FULL = 1, FIRST/MIDDLE/LAST = 2/3/4), each payload a
``wandb_internal_pb2.Record``. The history rows are what ``wandb sync`` uploads.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

pytest.importorskip("wandb")

from omegaconf import OmegaConf  # noqa: E402

from sacrl.loggers import WandbLogger, make_loggers  # noqa: E402
from sacrl.metrics import read_metrics  # noqa: E402
from sacrl.run import train  # noqa: E402
from tests.conftest import make_cfg  # noqa: E402

BLOCK, HEADER = 32768, 7


def wandb_records(path: Path) -> list:
    from wandb.proto import wandb_internal_pb2 as pb

    data = path.read_bytes()
    assert data[:4] == b":W&B", data[:7]
    records, pos, pending = [], HEADER, b""
    while pos + HEADER <= len(data):
        room = BLOCK - pos % BLOCK
        kind = data[pos + 6] if room >= HEADER else 0
        if kind == 0:  # too little room for a header, or zero padding: the next block
            pos += room
            continue
        length = int.from_bytes(data[pos + 4 : pos + 6], "little")
        pending += data[pos + HEADER : pos + HEADER + length]
        pos += HEADER + length
        if kind in (1, 4):  # FULL or LAST: a whole record
            record = pb.Record()
            record.ParseFromString(pending)
            records.append(record)
            pending = b""
    return records


def _value(item):
    for kind in ("integer", "number", "boolean", "text"):
        if item.HasField(kind):
            return getattr(item, kind)
    return json.loads(item.value_json) if item.value_json else None


def of_kind(records: list, kind: str) -> list:
    return [getattr(r, kind) for r in records if r.WhichOneof("record_type") == kind]


def history(run_file: Path) -> list[dict]:
    """The run's history rows, in order, without wandb's own _timestamp/_runtime."""
    rows = []
    for h in of_kind(finished_records(run_file), "history"):
        row = {(i.key or "/".join(i.nested_key)): _value(i) for i in h.item}
        rows.append({k: v for k, v in row.items() if k not in ("_timestamp", "_runtime")})
    return rows


def finished_records(run_file: Path, timeout: float = 30.0) -> list:
    """The records once the run's ``exit`` record is written: ``run.finish()`` returns before
    wandb's service process has written them all (seen: a 7-byte file, its header alone)."""
    deadline = time.monotonic() + timeout
    while True:
        records = wandb_records(run_file)
        if records and records[-1].WhichOneof("record_type") == "exit":
            return records
        assert time.monotonic() < deadline, f"{run_file}: no exit record after {timeout} s"
        time.sleep(0.05)


def run_files(run_dir: Path) -> list[Path]:
    """One ``run-<id>.wandb`` per process that logged, in the order the runs started (two
    starts within a second get folders ``offline-run-<time>-<id>`` and ``...-<id>-1``)."""
    files = (run_dir / "wandb").glob("offline-run-*/run-*.wandb")

    def started(run_file: Path) -> tuple[int, int]:
        at = of_kind(finished_records(run_file), "run")[0].start_time
        return at.seconds, at.nanos

    return sorted(files, key=started)


def config(*overrides: str) -> dict:
    return OmegaConf.to_container(make_cfg("logger=wandb", *overrides), resolve=True)


def new_logger(run_dir: Path, cfg: dict) -> WandbLogger:
    (logger,) = make_loggers(cfg["logger"], run_dir, cfg)
    return logger


ROWS = [
    {"frames": 100, "episodes": 1, "eval/return_mean": -5.0, "working_legs": 4},
    {"frames": 100, "episodes": 1, "eval/return_mean": -9.0, "working_legs": 3},  # after a switch
    {"frames": 200, "episodes": 2, "eval/return_mean": -7.0, "working_legs": 3},
]


def test_two_rows_at_one_frame_count_are_both_in_the_history(tmp_path):
    """The evaluations right before and right after a leg switch share ``frames``: each gets
    its own wandb step, and charts still use frames as their x-axis."""
    logger = new_logger(tmp_path, config())
    for row in ROWS:
        logger.log(row, step=row["frames"])
    logger.close()
    (run_file,) = run_files(tmp_path)
    rows = history(run_file)
    assert [{k: r[k] for k in ROWS[0]} for r in rows] == ROWS
    assert [r["_step"] for r in rows] == [0, 1, 2]
    metrics = of_kind(finished_records(run_file), "metric")
    assert any(m.glob_name == "*" and m.step_metric == "frames" for m in metrics)


def test_a_resumed_run_continues_the_same_wandb_run(tmp_path):
    """The id is kept in the run folder; the second process's steps go on from the first's,
    so ``wandb sync`` appends its rows instead of starting an unlinked run."""
    cfg = config()
    first = new_logger(tmp_path, cfg)
    for row in ROWS[:2]:
        first.log(row, step=row["frames"])
    first_id = first.run.id
    first.close()
    second = new_logger(tmp_path, cfg)
    second.log(ROWS[2], step=ROWS[2]["frames"])
    assert second.run.id == first_id
    second.close()
    files = run_files(tmp_path)
    assert len(files) == 2 and all(f.name == f"run-{first_id}.wandb" for f in files)
    assert [r["_step"] for f in files for r in history(f)] == [0, 1, 2]
    runs = [of_kind(finished_records(f), "run")[0] for f in files]
    assert {(r.run_id, r.run_group, r.display_name) for r in runs} == {
        (first_id, first.run.group, first.run.name)
    }


def test_every_run_has_a_group_without_its_seed_and_a_name_with_it(tmp_path):
    names, groups = {}, {}
    for label, overrides in {
        "s3": ["seed=3"],
        "s4": ["seed=4"],
        "lr": ["seed=3", "algo.lr=1e-3"],
        "td3": ["seed=3", "algo=td3"],
    }.items():
        logger = new_logger(tmp_path / label, config(*overrides))
        names[label], groups[label] = logger.run.name, logger.run.group
        logger.close()
    assert groups["s3"] == groups["s4"]  # seeds of one config: one group
    assert len({groups["s3"], groups["lr"], groups["td3"]}) == 3  # other configs: others
    assert groups["s3"].startswith("sac on reacher") and groups["td3"].startswith("td3 on")
    assert "seed=3" in names["s3"] and "seed=4" in names["s4"]
    assert all(len(g) <= 128 for g in groups.values())  # wandb's limit


def test_a_given_group_and_name_are_kept(tmp_path):
    cfg = config("logger.wandb.name=mine", "logger.wandb.group=ours")
    logger = new_logger(tmp_path, cfg)
    assert (logger.run.name, logger.run.group) == ("mine", "ours")
    logger.close()


def test_a_leg_switch_run_logs_every_metrics_row_to_wandb(tmp_path):
    """End to end through the loop: the switch at 100 frames writes two rows there (before
    and after it), and the wandb history holds every row of metrics.csv."""
    cfg = make_cfg(
        "env=ant_3leg",
        "env.disable_at.frames=100",
        "env.max_episode_steps=50",
        "eval.episodes=1",
        "total_frames=200",
        "logger=wandb",
    )
    train(cfg, tmp_path)
    table = read_metrics(tmp_path / "metrics.csv")
    at_switch = [r for r in table if int(r["frames"]) == 100]
    assert [r["working_legs"] for r in at_switch] == ["4", "3"]
    (run_file,) = run_files(tmp_path)
    logged = [
        (r["frames"], r.get("eval/return_mean"), r.get("working_legs")) for r in history(run_file)
    ]
    expected = [
        (
            int(r["frames"]),
            float(r["eval/return_mean"]) if r["eval/return_mean"] else None,
            int(r["working_legs"]),
        )
        for r in table
    ]
    assert len(logged) == len(expected)
    for (f, ret, legs), (f2, ret2, legs2) in zip(logged, expected, strict=True):
        assert (f, legs) == (f2, legs2)
        assert ret == ret2 or ret == pytest.approx(ret2, rel=1e-6)


def test_a_logger_is_any_target_node_with_no_registry(tmp_path):
    """A logger added by config alone: its ``_target_`` is built with the run folder and the
    config, gets every metrics row; none (and csv, in older run folders) name no
    constructor and add nothing."""
    from sacrl.run import train
    from tests.conftest import make_cfg
    from tests.helpers import RecordingLogger

    RecordingLogger.rows = []
    node = "+logger.mine={_target_: tests.helpers.RecordingLogger, tag: here}"
    train(make_cfg(node), tmp_path)
    frames = [r["step"] for r in RecordingLogger.rows]
    assert frames and frames == [int(r["frames"]) for r in _metrics(tmp_path)]
    assert {r["tag"] for r in RecordingLogger.rows} == {"here"}
    assert make_loggers({"csv": {}, "none": {}}, tmp_path, config={}) == []


def _metrics(run_dir):
    import csv

    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))
