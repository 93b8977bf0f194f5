"""A run folder is held by one process, a new run never lands in an occupied one, a resume
changes only what it may (and says so), divergence is a status of its own, and a damaged
metrics file or budget is caught."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from sacrl import __version__ as sacrl_version
from sacrl import checkpoint as ckpt
from sacrl import signals
from sacrl import status as run_status
from sacrl.errors import ConfigError, FolderInUse
from sacrl.resuming import RESUMES
from sacrl.run import train
from sacrl.rundir import held
from tests.conftest import make_cfg, metrics_rows
from tests.helpers import rows, sacrl


def test_a_held_folder_refuses_a_second_holder_naming_the_first(tmp_path):
    with held(tmp_path):
        with pytest.raises(FolderInUse, match=f"pid {os.getpid()} on "):
            with held(tmp_path):
                pass
    with held(tmp_path):  # released on exit
        pass


def test_a_killed_holder_leaves_no_stale_lock(tmp_path):
    code = textwrap.dedent(
        f"""
        import time, pathlib
        from sacrl.rundir import held
        with held(pathlib.Path({str(tmp_path)!r})):
            print("held", flush=True)
            time.sleep(60)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    with pytest.raises(FolderInUse, match=f"pid {proc.pid} "):
        with held(tmp_path):
            pass
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    with held(tmp_path):  # the kernel dropped the dead process's lock
        pass


def test_a_second_process_on_a_running_folder_stops_and_leaves_it_alone(tmp_path):
    run_dir = tmp_path / "run"
    train(make_cfg(), run_dir)
    before = (run_dir / "metrics.csv").read_bytes()
    with held(run_dir):  # as a live run would
        with pytest.raises(FolderInUse, match="in use by pid"):
            train(make_cfg("total_frames=600", f"resume={run_dir}"), run_dir)
    assert (run_dir / "metrics.csv").read_bytes() == before
    assert run_status.read(run_dir)["status"] == "done"


def test_a_new_run_refuses_an_occupied_folder(tmp_path):
    train(make_cfg("seed=0"), tmp_path)
    before = rows(tmp_path)
    with pytest.raises(ConfigError, match="already holds a run: continue it with resume="):
        train(make_cfg("seed=5", "algo.lr=1e-2"), tmp_path)
    assert rows(tmp_path) == before
    assert OmegaConf.load(tmp_path / "config.yaml").seed == 0


@pytest.mark.parametrize("override", ["algo.lr=0.01", "seed=3", "offpolicy.buffer_size=500"])
def test_a_resume_refuses_a_change_that_alters_results(tmp_path, override):
    train(make_cfg(), tmp_path)
    key = override.split("=")[0]
    with pytest.raises(ConfigError, match=rf"^{key}=.* is invalid on resume"):
        train(make_cfg(override, "total_frames=600", f"resume={tmp_path}"), tmp_path)
    assert run_status.read(tmp_path)["status"] == "done"


def test_a_mistyped_resume_leaves_a_finished_run_done(tmp_path):
    train(make_cfg(), tmp_path)
    with pytest.raises(ConfigError, match="algo.gamma"):
        train(make_cfg("algo.gamma=5", f"resume={tmp_path}"), tmp_path)
    assert run_status.read(tmp_path)["status"] == "done"


def test_a_resume_records_what_it_changed(tmp_path):
    train(make_cfg(), tmp_path)
    train(make_cfg("total_frames=600", "eval.every=300", f"resume={tmp_path}"), tmp_path)
    saved = OmegaConf.load(tmp_path / "config.yaml")
    assert saved.total_frames == 600 and saved.eval.every == 300 and saved.resume is None
    (entry,) = [json.loads(line) for line in (tmp_path / RESUMES).read_text().splitlines()]
    assert entry["frames"] == 300
    assert entry["changed"] == {"eval.every": [150, 300], "total_frames": [300, 600]}
    assert ckpt.load(tmp_path / "ckpt" / ckpt.LAST)["counters"]["frames"] == 600


def test_a_run_folder_records_the_sacrl_that_wrote_it(tmp_path):
    """version.json: sacrl's version and, run from this checkout, its commit; a resume keeps
    the folder's stamp and records its own version in resumes.jsonl."""
    train(make_cfg(), tmp_path)
    stamp = json.loads((tmp_path / "version.json").read_text())
    assert stamp["sacrl"] == sacrl_version
    head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                          cwd=Path(__file__).parent)  # fmt: skip
    if head.returncode == 0:  # the tests run from a checkout
        assert stamp["commit"] == head.stdout.strip() and isinstance(stamp["dirty"], bool)
    train(make_cfg("total_frames=600", f"resume={tmp_path}"), tmp_path)
    assert json.loads((tmp_path / "version.json").read_text()) == stamp
    (entry,) = [json.loads(line) for line in (tmp_path / RESUMES).read_text().splitlines()]
    assert entry["sacrl"] == sacrl_version
    assert ckpt.load(tmp_path / "ckpt" / ckpt.LAST)["counters"]["frames"] == 600


@pytest.mark.parametrize("stamp", [{"sacrl": "0.2.0"}, None])
def test_a_folder_of_another_minor_version_is_refused_on_resume(tmp_path, stamp):
    """Stamped by sacrl 0.2 (or by none, before the stamp): one line naming both versions,
    before any work; the folder is left as it was."""
    train(make_cfg(), tmp_path)
    if stamp is None:
        (tmp_path / "version.json").unlink()
    else:
        (tmp_path / "version.json").write_text(json.dumps(stamp))
    before = (tmp_path / "metrics.csv").read_text()
    out = sacrl(f"resume={tmp_path}", "total_frames=600", cwd=tmp_path)
    assert out.returncode == 2, out.stderr[-2000:]
    line = out.stderr.strip()
    assert "\n" not in line and line.startswith(f"sacrl: error: resume={tmp_path} is invalid")
    assert f"this is sacrl {sacrl_version}" in line
    assert ("sacrl 0.2.0" in line) if stamp else ("before sacrl 0.3" in line)
    assert (tmp_path / "metrics.csv").read_text() == before
    with pytest.raises(ConfigError, match="is invalid: it"):
        train(make_cfg("total_frames=600", f"resume={tmp_path}"), tmp_path)


def test_divergence_stops_the_run_as_diverged_and_writes_nan(tmp_path):
    summary = train(make_cfg("algo.lr=1e30", "ckpt_every=100"), tmp_path)
    assert summary["status"] == "diverged"
    status = run_status.read(tmp_path)
    assert status["status"] == "diverged" and "not finite" in status["error"]
    written = [r["train/loss_qvalue"] for r in metrics_rows(tmp_path)]
    assert written and math.isnan(float(written[-1])) and written[-1] == "nan"
    last = tmp_path / "ckpt" / ckpt.LAST
    if last.exists():  # the last checkpoint kept is a finite one
        state = ckpt.load(last)["algo"]
        assert all(t.isfinite().all() for t in state["q"].values())


def test_divergence_exits_with_its_own_code(tmp_path):
    out = sacrl("total_frames=300", "offpolicy.init_random_frames=100", "algo.lr=1e30",
                "algo.hidden_sizes=[32,32]", "offpolicy.batch_size=32", "eval.every=0",
                "runtime.threads=1",
                f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)  # fmt: skip
    assert out.returncode == 4, out.stderr
    assert "diverged" in out.stdout


def test_a_truncated_last_line_of_metrics_is_not_a_row(tmp_path):
    train(make_cfg(), tmp_path)
    with open(tmp_path / "metrics.csv", "a") as f:
        f.write("15")  # a process killed mid-write
    train(make_cfg("total_frames=600", f"resume={tmp_path}"), tmp_path)
    frames = [int(r["frames"]) for r in metrics_rows(tmp_path)]
    assert 15 not in frames and frames == sorted(frames) and frames[-1] == 600


def test_a_budget_that_is_not_whole_batches_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"total_frames=1020.*stop at 1050; use 1000 or 1050"):
        train(make_cfg("total_frames=1020"), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_the_final_policy_is_evaluated_at_the_budget(tmp_path):
    train(make_cfg("total_frames=400", "eval.every=150"), tmp_path)
    evals = [int(r["frames"]) for r in metrics_rows(tmp_path) if r["eval/return_mean"]]
    assert evals == [150, 300, 400]


def test_sighup_stops_like_sigterm_with_a_checkpoint(tmp_path):
    from tests.conftest import TINY

    run_dir = tmp_path / "run"
    args = [*TINY, "total_frames=200000", "ckpt_every=0", f"hydra.run.dir={run_dir}"]
    proc = subprocess.Popen([sys.executable, "-m", "sacrl", *args], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.time() + 120
    while not (run_dir / "metrics.csv").exists() and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGHUP)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 3, stderr
    assert run_status.read(run_dir)["status"] == "interrupted"
    assert ckpt.load(run_dir / "ckpt" / ckpt.LAST)["counters"]["frames"] >= 100


def _damage(path, how: str) -> None:
    data = bytearray(path.read_bytes())
    if how == "truncated":
        data = data[: len(data) // 2]
    elif how == "garbage":
        data = bytearray(b"not a checkpoint" * 100)
    else:  # one flipped bit in the last quarter (tensor data)
        data[len(data) * 3 // 4] ^= 0x10
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("how", ["truncated", "garbage", "bit"])
def test_a_damaged_checkpoint_is_found_and_the_previous_one_used(tmp_path, how):
    train(make_cfg("ckpt_every=100", "total_frames=350"), tmp_path)  # 100, 200, 300, 350
    last, prev = tmp_path / "ckpt" / ckpt.LAST, tmp_path / "ckpt" / ckpt.PREV
    assert ckpt.load(prev)["counters"]["frames"] == 300
    _damage(last, how)
    with pytest.raises(ckpt.DamagedCheckpoint, match="last.pt is damaged"):
        ckpt.load(last)
    train(make_cfg("ckpt_every=100", "total_frames=400", f"resume={tmp_path}"), tmp_path)
    frames = [int(r["frames"]) for r in metrics_rows(tmp_path)]
    assert frames == sorted(frames) and frames[-1] == 400  # rows after 300 were redone
    assert ckpt.load(last)["counters"]["frames"] == 400


def test_both_checkpoints_damaged_stop_with_one_line(tmp_path):
    train(make_cfg("ckpt_every=100"), tmp_path)
    for name in (ckpt.LAST, ckpt.PREV):
        _damage(tmp_path / "ckpt" / name, "truncated")
    out = sacrl(f"resume={tmp_path}", "total_frames=400", cwd=tmp_path)
    assert out.returncode == 2
    assert "last.pt is damaged" in out.stderr and "prev.pt is damaged" in out.stderr
    assert "Traceback" not in out.stderr


def test_a_checkpoint_written_before_checksums_still_loads(tmp_path):
    import torch

    torch.save({"counters": {"frames": 7}}, tmp_path / "old.pt")
    assert ckpt.load(tmp_path / "old.pt")["counters"]["frames"] == 7


def test_a_lost_checkpoint_does_not_restart_over_the_metrics(tmp_path):
    import shutil

    train(make_cfg(), tmp_path)
    shutil.rmtree(tmp_path / "ckpt")
    before = (tmp_path / "metrics.csv").read_bytes()
    with pytest.raises(ConfigError, match="metrics up to frame 300 but no checkpoint"):
        train(make_cfg("total_frames=600", f"resume={tmp_path}"), tmp_path)
    assert (tmp_path / "metrics.csv").read_bytes() == before


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and pgrep")
def test_es_workers_die_with_a_killed_parent(tmp_path):
    args = ["algo=es", "env=reacher", "algo.population=8", "algo.workers=2",
            "total_frames=100000000", "eval.every=0", "runtime.threads=1", "progress=false",
            f"hydra.run.dir={tmp_path / 'run'}"]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "sacrl", *args], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.time() + 120
    while len(_children(proc.pid)) < 2 and time.time() < deadline:
        time.sleep(0.2)
    workers = _children(proc.pid)
    assert len(workers) >= 2
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.time() + 20
    while any(_alive(w) for w in workers) and time.time() < deadline:
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers)


def test_a_run_killed_before_its_config_was_written_resumes(tmp_path):
    """Hydra writes .hydra/config.yaml before any of sacrl's work: resume= starts from it."""
    run_dir = tmp_path / "run"
    (run_dir / ".hydra").mkdir(parents=True)
    OmegaConf.save(make_cfg(), run_dir / ".hydra" / "config.yaml")
    out = sacrl(f"resume={run_dir}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "done after 300 frames" in out.stdout and (run_dir / "config.yaml").exists()


def test_ctrl_c_while_starting_up_ends_with_one_line(tmp_path):
    from tests.conftest import TINY

    proc = subprocess.Popen([sys.executable, "-m", "sacrl", *TINY], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    # Ctrl-C once torch's import has begun (its library is mapped): inside sacrl's imports.
    # A fixed delay (0.5 s) landed before the interpreter ran at all on a loaded host, where
    # SIGINT's default action ends the process (-2) before any Python code can answer it.
    maps, deadline = Path(f"/proc/{proc.pid}/maps"), time.monotonic() + 120
    while "libtorch" not in maps.read_text() and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 3
    assert "Traceback" not in stderr and len(stderr.strip().splitlines()) <= 2, stderr


def test_a_ctrl_c_that_a_library_swallowed_while_starting_stops_the_run(tmp_path, monkeypatch):
    """Ctrl-C while the imports load raises KeyboardInterrupt inside them; one import caught
    it once and the run went on to its end (exit 0, seen under load). The request is
    recorded as well, so the loop stops at its first check, and it is used up."""
    monkeypatch.setitem(signals._startup, "requested", True)  # what watch_startup records
    summary = train(make_cfg(), tmp_path)
    assert summary["status"] == "interrupted" and summary["frames"] == 50  # one batch
    assert run_status.read(tmp_path)["status"] == "interrupted"
    assert not signals.stop_requested_at_startup()
    assert train(make_cfg("resume=" + str(tmp_path)), tmp_path)["status"] == "done"


def test_a_full_disk_leaves_no_partial_checkpoint(tmp_path, monkeypatch):
    import errno

    ckpt.save_atomic({"counters": {"frames": 1}}, tmp_path / ckpt.LAST, keep_previous=True)

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        ckpt.save_atomic({"counters": {"frames": 2}}, tmp_path / ckpt.LAST, keep_previous=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == [ckpt.LAST]
    assert ckpt.load(tmp_path / ckpt.LAST)["counters"]["frames"] == 1
    monkeypatch.undo()
    run_status.write(tmp_path, "running")
    monkeypatch.setattr(run_status, "write", lambda *a, **k: full(0))
    run_status.write_failure(tmp_path, OSError(errno.ENOSPC, "full"))  # no second error
