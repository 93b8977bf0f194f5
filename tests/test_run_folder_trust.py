"""A run folder cannot be turned against its user: a crafted checkpoint or config.yaml runs
nothing, and a folder whose files disagree (metrics against checkpoint, config against
checkpoint) is refused in one line with nothing changed."""

from __future__ import annotations

import copyreg
import json
import os
import shutil
from pathlib import Path

import mujoco
import pytest
from omegaconf import OmegaConf

from sacrl import checkpoint as ckpt
from sacrl import status as run_status
from sacrl.errors import ConfigError
from sacrl.evaluate import main as evaluate_main
from sacrl.report import main as report_main
from sacrl.reporting.runs import load_run
from sacrl.resuming import RESUMES, resumed_config
from sacrl.run import train
from tests.conftest import TINY, make_cfg
from tests.helpers import sacrl


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A tiny finished SAC run (300 frames), copied by each test that changes it."""
    run_dir = tmp_path_factory.mktemp("finished") / "run"
    train(make_cfg(), run_dir)
    return run_dir


@pytest.fixture
def run(finished, tmp_path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(finished, copy)
    return copy


def resume(run_dir: Path, *overrides: str):
    """Resume as ``python -m sacrl resume=<run_dir> ...`` does: the folder's config.yaml with
    the command line's overrides on top."""
    return train(resumed_config(run_dir, list(overrides)), run_dir)


class _RunsShell:
    """Unpickled, it would run a shell command: what a checkpoint made to attack does."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _plant_checkpoint(run_dir: Path, marker: Path) -> None:
    """Every checkpoint of the folder replaced by one that runs a command on loading, with a
    valid checksum header (the header tells damage, not intent)."""
    for name in (ckpt.LAST, ckpt.BEST, ckpt.PREV):
        ckpt.save_atomic({"algo": _RunsShell(marker), "counters": {"frames": 1}},
                         run_dir / "ckpt" / name)  # fmt: skip


def _one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def test_a_crafted_checkpoint_runs_nothing_on_resume_init_from_evaluate_or_report(
    run, tmp_path, capsys
):
    marker = tmp_path / "ran"
    _plant_checkpoint(run, marker)

    out = sacrl(f"resume={run}", "total_frames=600", cwd=tmp_path)
    assert out.returncode == 2
    assert "last.pt is not a sacrl checkpoint" in _one_line(out.stderr) and not marker.exists()
    assert "posix.system" in out.stderr  # names what it asked for

    new = tmp_path / "new"
    out = sacrl(*TINY, f"init_from={run}", f"hydra.run.dir={new}", cwd=tmp_path)
    assert out.returncode == 2 and "not a sacrl checkpoint" in _one_line(out.stderr)
    assert not marker.exists()

    for which in ("last", "best"):
        assert evaluate_main([str(run), f"ckpt={which}", "episodes=1"]) == 2
        assert "not a sacrl checkpoint" in capsys.readouterr().err
    report_main([str(run)])
    assert not marker.exists()
    assert run_status.read(run)["status"] == "done"  # the refused resume changed nothing


def test_a_checkpoint_of_another_mujoco_says_so_and_is_no_damage(tmp_path):
    """Whole (its checksum holds) but unreadable here: an MjData whose serialization version
    is not this MuJoCo's. One line naming the versions, no fallback to prev.pt (which the
    same MuJoCo wrote)."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    state = bytearray(mujoco.MjData(model).__reduce_ex__(2)[2])
    state[0] ^= 0xFF  # the serialization version byte

    class OtherMujoco:
        @property
        def __class__(self):  # pickled as an MjData (pickle checks __newobj__'s class)
            return mujoco.MjData

        def __reduce__(self):
            return copyreg.__newobj__, (mujoco.MjData,), bytes(state)

    ckpt.save_atomic({"env": OtherMujoco()}, tmp_path / ckpt.LAST)
    ckpt.save_atomic({"env": OtherMujoco()}, tmp_path / ckpt.LAST, keep_previous=True)
    with pytest.raises(ckpt.IncompatibleCheckpoint) as err:
        ckpt.load_last(tmp_path)
    line = str(err.value)
    assert "last.pt cannot be read here" in line and f"mujoco {mujoco.__version__}" in line
    assert "prev.pt" not in line and "\n" not in line


def test_a_config_that_names_other_code_runs_nothing(run, tmp_path, capsys):
    marker = tmp_path / "ran"
    saved = OmegaConf.load(run / "config.yaml")
    saved.algo = {"_target_": "os.system", "_args_": [f"touch {marker}"]}
    OmegaConf.save(saved, run / "config.yaml")

    out = sacrl(f"resume={run}", "total_frames=600", cwd=tmp_path)
    assert out.returncode == 2 and not marker.exists()
    line = _one_line(out.stderr)
    assert "config.yaml is not allowed: algo._target_=os.system is outside" in line
    assert evaluate_main([str(run), "episodes=1"]) == 2 and not marker.exists()
    assert "SACRL_TRUSTED_TARGETS" in capsys.readouterr().err
    report_main([str(run)])  # the report reads configs, it never builds from them
    assert not marker.exists()


@pytest.mark.parametrize(
    "text, says",
    [
        ("algo: !!python/object/apply:os.system ['touch {marker}']\n", "is not a valid config"),
        ("", "is not a valid config: it is empty"),
        ("- seed\n- 0\n", "is not a valid config: it is a list"),
        ("seed: [0\n", "is not a valid config"),
    ],
    ids=["python-tag", "empty", "list", "unclosed"],
)
def test_a_config_that_is_not_a_mapping_of_keys_is_one_line(run, tmp_path, text, says):
    marker = tmp_path / "ran"
    (run / "config.yaml").write_text(text.format(marker=marker))
    with pytest.raises(ConfigError, match=f"config.yaml {says}") as err:
        resume(run, "total_frames=600")
    assert "\n" not in str(err.value) and not marker.exists()
    assert run_status.read(run)["status"] == "done"


@pytest.mark.parametrize("how", ["deleted", "emptied", "header only"])
def test_lost_metrics_refuse_the_resume_and_change_nothing(run, how):
    metrics = run / "metrics.csv"
    if how == "deleted":
        metrics.unlink()
    else:
        header = metrics.read_text().splitlines()[0] + "\n"
        metrics.write_text("" if how == "emptied" else header)
    before = metrics.read_bytes() if metrics.exists() else None
    with pytest.raises(ConfigError, match=r"metrics.csv holds 0 rows up to frame 300, but"):
        resume(run, "total_frames=600")
    assert (metrics.read_bytes() if metrics.exists() else None) == before
    assert run_status.read(run)["status"] == "done" and not (run / RESUMES).exists()


def test_a_metrics_file_cut_short_refuses_the_resume(run):
    metrics = run / "metrics.csv"
    metrics.write_text("".join(metrics.read_text().splitlines(keepends=True)[:2]))
    with pytest.raises(ConfigError, match=r"holds 1 rows up to frame 300, but ckpt/ was saved"):
        resume(run, "total_frames=600")


@pytest.mark.parametrize("key, value", [("seed", 5), ("algo.lr", 0.001)])
def test_a_hand_edited_config_is_checked_against_the_checkpoint(run, key, value):
    saved = OmegaConf.load(run / "config.yaml")
    was = OmegaConf.select(saved, key)
    OmegaConf.update(saved, key, value)
    OmegaConf.save(saved, run / "config.yaml")
    edited = (run / "config.yaml").read_bytes()
    with pytest.raises(ConfigError) as err:
        resume(run, "total_frames=600")
    assert f"config.yaml says {key}={value}, but ckpt/ was trained with {key}={was}" in str(
        err.value
    )
    assert (run / "config.yaml").read_bytes() == edited and not (run / RESUMES).exists()
    assert run_status.read(run)["status"] == "done"


def test_a_deleted_config_is_refused_not_replaced_by_hydras_first_copy(run):
    """After an extending resume config.yaml says total_frames=600; .hydra/ still says 300."""
    resume(run, "total_frames=600")
    (run / ".hydra").mkdir()
    first = OmegaConf.load(run / "config.yaml")
    first.total_frames = 300
    OmegaConf.save(first, run / ".hydra" / "config.yaml")
    (run / "config.yaml").unlink()
    with pytest.raises(ConfigError, match="config.yaml is missing, though it holds ckpt/last.pt"):
        train(make_cfg("total_frames=900", f"resume={run}"), run)
    assert not (run / "config.yaml").exists()


def test_a_checkpoint_of_another_algorithm_is_one_line_and_the_run_stays_done(run, tmp_path):
    other = tmp_path / "td3"
    train(make_cfg("algo=td3"), other)
    shutil.rmtree(run / "ckpt")
    shutil.copytree(other / "ckpt", run / "ckpt")
    with pytest.raises(
        ConfigError, match="but ckpt/ was trained with algo._target_=sacrl.algos.td3"
    ):
        resume(run, "total_frames=600")
    assert run_status.read(run)["status"] == "done"

    # a checkpoint that records no config (written before this check): the state itself
    # does not fit, in one line
    state = ckpt.load(run / "ckpt" / ckpt.LAST)
    del state["folder"]
    ckpt.save_atomic(state, run / "ckpt" / ckpt.LAST)
    with pytest.raises(ConfigError, match="does not fit this run's algorithm") as err:
        resume(run, "total_frames=600")
    assert "\n" not in str(err.value) and run_status.read(run)["status"] == "done"


def test_a_checkpoint_without_its_folder_record_still_resumes(run):
    """The previous version of the format (no ``folder`` entry) loads and continues."""
    state = ckpt.load(run / "ckpt" / ckpt.LAST)
    del state["folder"]
    ckpt.save_atomic(state, run / "ckpt" / ckpt.LAST)
    assert resume(run, "total_frames=600")["frames"] == 600


def test_a_resume_after_a_crash_records_the_frames_it_started_from(run):
    run_status.write_failure(run, RuntimeError("the machine went down"))
    resume(run, "total_frames=600")
    (entry,) = [json.loads(line) for line in (run / RESUMES).read_text().splitlines()]
    assert entry["frames"] == 300


def test_the_report_marks_a_metrics_file_cut_short_as_unfinished(run):
    assert load_run(run).verdict() is None
    metrics = run / "metrics.csv"
    metrics.write_text("".join(metrics.read_text().splitlines(keepends=True)[:3]))
    kind, why = load_run(run).verdict()
    assert kind == "unfinished"
    assert why.startswith("metrics.csv was cut short: it ends at frame 150 with 2 rows, but")


def test_a_checkpoint_holding_a_class_of_an_earlier_sacrl_gets_one_line(tmp_path):
    """Before checkpoints loaded as weights only, the stairs' snapshot held a ``Spread``."""
    from sacrl.envs.stairs import Spread

    ckpt.save_atomic({"env": {"core": {"spread": Spread()}}}, tmp_path / ckpt.LAST)
    with pytest.raises(ckpt.UnsafeCheckpoint, match="was written by an earlier sacrl") as err:
        ckpt.load(tmp_path / ckpt.LAST)
    assert "sacrl.envs.stairs.Spread" in str(err.value) and "\n" not in str(err.value)


def test_a_checkpoint_loads_in_a_process_that_never_imported_tensordict(finished):
    """tensordict registers its types with torch's weights-only loader when imported: the
    load must not depend on whether something imported it first (a script, a notebook)."""
    import subprocess
    import sys

    code = ("import sys; from sacrl import checkpoint as ckpt; "
            f"print(sorted(ckpt.load({str(finished / 'ckpt' / ckpt.LAST)!r})))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-1500:]
    assert "'buffer'" in out.stdout and "'folder'" in out.stdout
