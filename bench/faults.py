"""Fault injection: what a careful user can do to a run folder, done to it, and what came out.

Each case runs ``python -m sacrl`` in subprocesses on a tiny Reacher config in a scratch
folder, injects one fault (kill -9 at a random moment, two processes on one folder, a
damaged checkpoint or metrics file, a resume that changes a key, a diverging run, a full
disk, signals during start-up, a bad value...) and checks what a user would expect. The
table goes to ``bench/results/faults.md`` (+ ``.json``): case, expected, observed, pass.

    python bench/faults.py                 # every case (about 10-20 minutes on 2 cores)
    python bench/faults.py --only kill bad # cases whose name contains a word
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

RESULTS = Path(__file__).parent / "results"
TINY = ["total_frames=600", "offpolicy.init_random_frames=100", "offpolicy.frames_per_batch=50",
        "offpolicy.batch_size=32", "offpolicy.buffer_size=1000", "offpolicy.log_every=100",
        "eval.every=150", "eval.episodes=2", "ckpt_every=100", "algo.hidden_sizes=[32,32]",
        "runtime.threads=1", "progress=false"]  # fmt: skip
CASES: list[tuple[str, str, Callable]] = []


def case(name: str, expected: str):
    def register(fn):
        CASES.append((name, expected, fn))
        return fn

    return register


def sacrl(*args: str, cwd: Path, wait: bool = True, timeout: float = 600, **kw):
    cmd = [sys.executable, "-m", "sacrl", *args]
    if not wait:
        return subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, **kw)  # fmt: skip
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, **kw)


def one_line(out) -> bool:
    err = out.stderr.strip().splitlines()
    return "Traceback" not in out.stderr and len(err) <= 2


def params(run: Path):
    """Every tensor of the run's last algorithm state, flat (empty without a checkpoint)."""
    import torch

    from sacrl import checkpoint as ckpt

    if not (run / "ckpt" / "last.pt").exists():
        return torch.empty(0)
    out = []

    def walk(tree):
        if isinstance(tree, torch.Tensor):
            out.append(tree.flatten().double())
        elif isinstance(tree, dict):
            for key in sorted(tree, key=str):
                walk(tree[key])
        elif isinstance(tree, (list, tuple)):
            for item in tree:
                walk(item)

    walk(ckpt.load(run / "ckpt" / "last.pt")["algo"])
    return torch.cat(out)


def run_status_of(run: Path) -> str | None:
    try:
        return json.loads((run / "status.json").read_text()).get("status")
    except (OSError, ValueError):
        return None


def evals(run: Path) -> list[tuple[str, str]]:
    import csv

    with open(run / "metrics.csv", newline="") as f:
        return [(r["frames"], r["eval/return_mean"]) for r in csv.DictReader(f)]


def wait_for(path: Path, timeout: float = 120) -> None:
    deadline = time.time() + timeout
    while not path.exists() and time.time() < deadline:
        time.sleep(0.1)


def reference(tmp: Path) -> Path:
    ref = tmp / "reference"
    if not ref.exists():
        sacrl(*TINY, f"hydra.run.dir={ref}", cwd=tmp)
    return ref


@case(
    "kill -9 at random moments, resumed each time",
    "final weights and evaluations equal an uninterrupted run",
)  # noqa: E501
def kill_random(tmp: Path) -> tuple[bool, str]:
    ref, run = reference(tmp), tmp / "killed"
    rng, kills = random.Random(0), 0
    proc = sacrl(*TINY, f"hydra.run.dir={run}", cwd=tmp, wait=False)
    for _ in range(4):
        wait_for(run / "ckpt" / "last.pt")
        time.sleep(rng.uniform(0.0, 3.0))
        if proc.poll() is not None:
            break
        proc.kill()
        proc.wait()
        kills += 1
        proc = sacrl(f"resume={run}", cwd=tmp, wait=False)
    proc.communicate(timeout=600)
    import torch

    same = torch.equal(params(run), params(ref))
    ev_same = [e for e in evals(run) if e[1]] == [e for e in evals(ref) if e[1]]
    return same and ev_same, f"{kills} kills, weights equal: {same}, evaluations equal: {ev_same}"


@case(
    "two resumes of one folder, 1 s apart",
    "the second stops with one line naming the holder; the folder stays whole",
)  # noqa: E501
def two_resumes(tmp: Path) -> tuple[bool, str]:
    run = tmp / "twice"
    sacrl(*TINY, f"hydra.run.dir={run}", cwd=tmp)
    first = sacrl(f"resume={run}", "total_frames=3000", cwd=tmp, wait=False)
    time.sleep(1.0)
    second = sacrl(f"resume={run}", "total_frames=3000", cwd=tmp)
    first.communicate(timeout=600)
    held = second.returncode == 2 and "in use by pid" in second.stderr and one_line(second)
    params(run)  # loads: checksum checked
    return (
        held and first.returncode == 0,
        f"second exit {second.returncode}: {second.stderr.strip()[-120:]}",
    )  # noqa: E501


@case(
    "a new run aimed at a finished run's folder",
    "refused (exit 2), nothing trained, metrics unchanged",
)  # noqa: E501
def new_into_old(tmp: Path) -> tuple[bool, str]:
    ref = reference(tmp)
    before = (ref / "metrics.csv").read_bytes()
    out = sacrl(*TINY, "seed=5", "algo.lr=1e-2", f"hydra.run.dir={ref}", cwd=tmp)
    same = (ref / "metrics.csv").read_bytes() == before
    return out.returncode == 2 and same and one_line(
        out
    ), f"exit {out.returncode}, metrics unchanged: {same}"  # noqa: E501


@case(
    "resume with algo.lr=, seed=, offpolicy.buffer_size= changed",
    "each refused naming the key; status stays done",
)  # noqa: E501
def resume_changes(tmp: Path) -> tuple[bool, str]:
    ref = reference(tmp)
    seen = []
    for override in ("algo.lr=0.01", "seed=5", "offpolicy.buffer_size=500", "algo.gamma=5"):
        out = sacrl(f"resume={ref}", override, cwd=tmp)
        status = json.loads((ref / "status.json").read_text())["status"]
        seen.append(
            out.returncode == 2 and override.split("=")[0] in out.stderr and status == "done"
        )  # noqa: E501
    return all(seen), f"refused and done: {seen}"


@case("resume extending total_frames", "applied, config.yaml shows it, resumes.jsonl records it")
def resume_extend(tmp: Path) -> tuple[bool, str]:
    run = tmp / "extend"
    sacrl(*TINY, f"hydra.run.dir={run}", cwd=tmp)
    out = sacrl(f"resume={run}", "total_frames=800", cwd=tmp)
    text = (run / "config.yaml").read_text()
    log = (run / "resumes.jsonl").read_text() if (run / "resumes.jsonl").exists() else ""
    ok = out.returncode == 0 and "total_frames: 800" in text and "total_frames" in log
    return ok, f"exit {out.returncode}, config says 800: {'total_frames: 800' in text}"


@case(
    "algo.lr=1e30 (divergence: float32 overflows within a few updates)",
    "exit 4, status diverged, nan in metrics, no non-finite checkpoint",
)  # noqa: E501
def diverge(tmp: Path) -> tuple[bool, str]:
    run = tmp / "diverge"
    out = sacrl(*TINY, "algo.lr=1e30", f"hydra.run.dir={run}", cwd=tmp)
    status = json.loads((run / "status.json").read_text())
    nan = "nan" in (run / "metrics.csv").read_text()
    finite = True
    if (run / "ckpt" / "last.pt").exists():
        finite = bool(params(run).isfinite().all())
    ok = out.returncode == 4 and status["status"] == "diverged" and nan and finite
    return ok, f"exit {out.returncode}, status {status['status']}, nan written: {nan}"


def _damage(path: Path, how: str) -> None:
    data = bytearray(path.read_bytes())
    if how == "truncated":
        data = data[: len(data) // 2]
    elif how == "garbage":
        data = bytearray(os.urandom(len(data)))
    else:
        data[len(data) * 3 // 4] ^= 0x01
    path.write_bytes(bytes(data))


@case(
    "last.pt truncated / garbage / one flipped bit",
    "found; the previous checkpoint used with a warning; the run finishes",
)  # noqa: E501
def damaged_last(tmp: Path) -> tuple[bool, str]:
    seen = []
    for how in ("truncated", "garbage", "bit"):
        run = tmp / f"damaged_{how}"
        sacrl(*TINY, "total_frames=550", f"hydra.run.dir={run}", cwd=tmp)
        _damage(run / "ckpt" / "last.pt", how)
        out = sacrl(f"resume={run}", "total_frames=600", cwd=tmp)
        seen.append(out.returncode == 0 and "previous checkpoint" in out.stdout + out.stderr)
    return all(seen), f"fell back and finished: {seen}"


@case("last.pt and prev.pt both damaged", "one line naming both, exit 2")
def damaged_both(tmp: Path) -> tuple[bool, str]:
    run = tmp / "damaged_both"
    sacrl(*TINY, f"hydra.run.dir={run}", cwd=tmp)
    for name in ("last.pt", "prev.pt"):
        _damage(run / "ckpt" / name, "truncated")
    out = sacrl(f"resume={run}", "total_frames=700", cwd=tmp)
    ok = out.returncode == 2 and one_line(out) and "prev.pt" in out.stderr
    return ok, f"exit {out.returncode}: {out.stderr.strip()[-120:]}"


@case("ckpt/ deleted, then resume", "refused: metrics say training happened")
def lost_ckpt(tmp: Path) -> tuple[bool, str]:
    import shutil

    run = tmp / "lost"
    sacrl(*TINY, f"hydra.run.dir={run}", cwd=tmp)
    shutil.rmtree(run / "ckpt")
    out = sacrl(f"resume={run}", "total_frames=700", cwd=tmp)
    return out.returncode == 2 and one_line(
        out
    ), f"exit {out.returncode}: {out.stderr.strip()[-100:]}"  # noqa: E501


@case(
    "metrics.csv's last line cut mid-write, then resume",
    "the partial line dropped, frames increasing",
)  # noqa: E501
def cut_metrics(tmp: Path) -> tuple[bool, str]:
    run = tmp / "cut"
    sacrl(*TINY, f"hydra.run.dir={run}", cwd=tmp)
    with open(run / "metrics.csv", "a") as f:
        f.write("15")
    sacrl(f"resume={run}", "total_frames=700", cwd=tmp)
    frames = [int(f) for f, _ in evals(run)]
    return 15 not in frames and frames == sorted(frames), f"frames {frames}"


@case("ES parent killed with -9", "its worker processes are gone within seconds")
def es_orphans(tmp: Path) -> tuple[bool, str]:
    run = tmp / "es"
    proc = sacrl("algo=es", "algo.population=8", "algo.workers=2", "total_frames=100000000",
                 "eval.every=0", "runtime.threads=1", f"hydra.run.dir={run}", cwd=tmp, wait=False)  # fmt: skip  # noqa: E501
    deadline = time.time() + 120
    kids: list[int] = []
    while len(kids) < 2 and time.time() < deadline:
        out = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True)
        kids = [int(p) for p in out.stdout.split()]
        time.sleep(0.2)
    proc.kill()
    proc.wait()
    time.sleep(5)
    alive = [k for k in kids if Path(f"/proc/{k}").exists()
             and Path(f"/proc/{k}/stat").read_text().split()[2] != "Z"]  # fmt: skip
    return len(kids) >= 2 and not alive, f"{len(kids)} workers, alive after 5 s: {len(alive)}"


@case(
    "Ctrl-C during start-up; then SIGHUP while training",
    "one line, exit 3; SIGHUP: exit 3 and a checkpoint",
)  # noqa: E501
def signals(tmp: Path) -> tuple[bool, str]:
    proc = sacrl(*TINY, f"hydra.run.dir={tmp / 'sigint'}", cwd=tmp, wait=False)
    time.sleep(0.4)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    quiet = proc.returncode == 3 and "Traceback" not in err
    run = tmp / "sighup"
    proc = sacrl(*TINY, "total_frames=200000", "ckpt_every=0", f"hydra.run.dir={run}", cwd=tmp,
                 wait=False)  # fmt: skip
    wait_for(run / "metrics.csv")
    proc.send_signal(signal.SIGHUP)
    proc.communicate(timeout=120)
    hup = proc.returncode == 3 and (run / "ckpt" / "last.pt").exists()
    return quiet and hup, f"SIGINT at start-up quiet: {quiet}; SIGHUP checkpointed: {hup}"


@case(
    "disk full (a 3 MB tmpfs) while checkpointing", "one line, a failure recorded, no partial file"
)  # noqa: E501
def disk_full(tmp: Path) -> tuple[bool, str]:
    mnt = tmp / "small"
    mnt.mkdir()
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mnt)],
                           capture_output=True, text=True)  # fmt: skip
    if mount.returncode != 0:
        return False, f"not run: mount failed ({mount.stderr.strip()[:80]})"
    try:
        run = mnt / "run"
        out = sacrl(*TINY, "offpolicy.buffer_size=100000", "total_frames=20000",
                    f"hydra.run.dir={run}", cwd=tmp)  # fmt: skip
        partial = list(run.rglob("*.tmp"))
        status = run_status_of(run)
        ok = out.returncode == 1 and one_line(out) and not partial and status == "failed"
        return ok, (f"exit {out.returncode}, partial files {len(partial)}, status {status}: "
                    f"{out.stderr.strip()[-100:]}")  # fmt: skip
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def _copy_of_reference(tmp: Path, name: str) -> Path:
    import shutil

    run = tmp / name
    shutil.copytree(reference(tmp), run)
    return run


def _unchanged(run: Path, *names: str):
    """A snapshot of files, to tell later whether a refused command changed any."""
    return {n: (run / n).read_bytes() if (run / n).exists() else None for n in names}


def _evaluate(run: Path, *args: str):
    return subprocess.run([sys.executable, "-m", "sacrl.evaluate", str(run), *args],
                          capture_output=True, text=True, timeout=300)  # fmt: skip


def _report(run: Path, out: Path):
    return subprocess.run([sys.executable, "-m", "sacrl.report", str(run), "--out", str(out)],
                          capture_output=True, text=True, timeout=300)  # fmt: skip


_SHELL_PICKLE = (
    "import os, sys, torch\n"
    "from sacrl import checkpoint as ckpt\n"
    "class Shell:\n"
    "    def __reduce__(self):\n"
    "        return os.system, ('touch ' + sys.argv[2],)\n"
    "for n in ('last.pt', 'best.pt', 'prev.pt'):\n"
    "    ckpt.save_atomic({'algo': Shell(), 'counters': {'frames': 1}}, sys.argv[1] + '/' + n)\n"
)


@case(
    "a checkpoint crafted to run a shell command (valid checksum), dropped into a run folder",
    "resume=, init_from=, sacrl.evaluate: one line, exit 2; sacrl.report: nothing runs",
)  # noqa: E501
def crafted_checkpoint(tmp: Path) -> tuple[bool, str]:
    run, marker = _copy_of_reference(tmp, "crafted_ckpt"), tmp / "crafted_ckpt_ran"
    subprocess.run([sys.executable, "-c", _SHELL_PICKLE, str(run / "ckpt"), str(marker)],
                   check=True)  # fmt: skip
    outs = [sacrl(f"resume={run}", "total_frames=900", cwd=tmp),
            sacrl(*TINY, f"init_from={run}", f"hydra.run.dir={tmp / 'crafted_init'}", cwd=tmp),
            _evaluate(run), _evaluate(run, "ckpt=best")]  # fmt: skip
    _report(run, tmp / "crafted_report")
    refused = [o.returncode == 2 and one_line(o) and "not a sacrl checkpoint" in o.stderr
               for o in outs]  # fmt: skip
    ok = all(refused) and not marker.exists()
    return ok, f"refused in one line: {refused}; the command ran: {marker.exists()}"


@case(
    "config.yaml naming _target_: os.system (or a !!python tag)",
    "resume= and sacrl.evaluate: one line naming the file, exit 2; nothing runs",
)
def crafted_config(tmp: Path) -> tuple[bool, str]:
    marker, seen = tmp / "crafted_cfg_ran", []
    for how in ("target", "tag"):
        run = _copy_of_reference(tmp, f"crafted_cfg_{how}")
        text = (run / "config.yaml").read_text()
        if how == "target":
            text = text.replace("algo:\n", f"algo:\n  _args_: ['touch {marker}']\n", 1)
            text = text.replace("_target_: sacrl.algos.sac.SAC", "_target_: os.system", 1)
        else:
            text = f"algo: !!python/object/apply:os.system ['touch {marker}']\n" + text
        (run / "config.yaml").write_text(text)
        for out in (sacrl(f"resume={run}", "total_frames=900", cwd=tmp), _evaluate(run)):
            seen.append(out.returncode == 2 and one_line(out) and "config.yaml" in out.stderr)
        _report(run, tmp / f"crafted_cfg_{how}_report")
    return all(seen) and not marker.exists(), f"refused: {seen}; ran: {marker.exists()}"


@case(
    "metrics.csv deleted / emptied / header only, checkpoint intact; then resume",
    "one line, exit 2, the folder unchanged",
)
def lost_metrics(tmp: Path) -> tuple[bool, str]:
    seen = []
    for how in ("deleted", "emptied", "header"):
        run = _copy_of_reference(tmp, f"metrics_{how}")
        metrics = run / "metrics.csv"
        header = metrics.read_text().splitlines()[0] + "\n"
        metrics.unlink() if how == "deleted" else metrics.write_text(
            "" if how == "emptied" else header
        )
        before = _unchanged(run, "metrics.csv", "status.json", "config.yaml")
        out = sacrl(f"resume={run}", "total_frames=900", cwd=tmp)
        same = _unchanged(run, "metrics.csv", "status.json", "config.yaml") == before
        seen.append(out.returncode == 2 and one_line(out) and "metrics.csv" in out.stderr
                    and same and not (run / "resumes.jsonl").exists())  # fmt: skip
    return all(seen), f"refused, unchanged: {seen}"


@case(
    "config.yaml edited by hand (seed: 5; algo.lr: 0.001), then resume",
    "one line naming the key and the checkpoint's value, exit 2, unchanged",
)
def edited_config(tmp: Path) -> tuple[bool, str]:
    seen = []
    for old, new, key in (("seed: 0", "seed: 5", "seed"), ("lr: 0.0003", "lr: 0.001", "lr")):
        run = _copy_of_reference(tmp, f"edited_{key}")
        text = (run / "config.yaml").read_text()
        (run / "config.yaml").write_text(text.replace(old, new, 1))
        before = _unchanged(run, "metrics.csv", "status.json", "config.yaml")
        out = sacrl(f"resume={run}", "total_frames=900", cwd=tmp)
        same = _unchanged(run, "metrics.csv", "status.json", "config.yaml") == before
        seen.append(out.returncode == 2 and one_line(out) and "was trained with" in out.stderr
                    and key in out.stderr and same)  # fmt: skip
    return all(seen), f"refused, unchanged: {seen}"


@case(
    "config.yaml deleted after an extending resume (.hydra/ says the old budget)",
    "one line, exit 2; the stale .hydra copy is not used",
)
def deleted_config(tmp: Path) -> tuple[bool, str]:
    run = tmp / "deleted_cfg"
    sacrl(*TINY, f"hydra.run.dir={run}", cwd=tmp)
    sacrl(f"resume={run}", "total_frames=800", cwd=tmp)
    (run / "config.yaml").unlink()
    out = sacrl(f"resume={run}", cwd=tmp)
    ok = out.returncode == 2 and one_line(out) and not (run / "config.yaml").exists()
    return ok, f"exit {out.returncode}: {out.stderr.strip()[-110:]}"


@case(
    "a new run refused because its folder holds a run",
    "that folder's .hydra/ untouched",
)
def refused_hydra(tmp: Path) -> tuple[bool, str]:
    run = _copy_of_reference(tmp, "refused_hydra")
    before = {p.name: p.read_bytes() for p in (run / ".hydra").iterdir()}
    out = sacrl(*TINY, "seed=3", f"hydra.run.dir={run}", cwd=tmp)
    after = {p.name: p.read_bytes() for p in (run / ".hydra").iterdir()}
    return (
        out.returncode == 2 and before == after,
        f"exit {out.returncode}, .hydra same: {before == after}",
    )  # noqa: E501


@case(
    "sacrl.report on a run whose metrics.csv was cut short (status.json: done)",
    "the run is listed as unfinished, with its last frame",
)
def report_cut(tmp: Path) -> tuple[bool, str]:
    run = _copy_of_reference(tmp, "report_cut")
    lines = (run / "metrics.csv").read_text().splitlines(keepends=True)
    (run / "metrics.csv").write_text("".join(lines[:3]))
    _report(run, tmp / "report_cut_out")
    text = (tmp / "report_cut_out" / "report.md").read_text()
    ok = "cut short" in text and f"frame {lines[2].split(',')[0]}" in text
    return ok, "listed as cut short with its last frame" if ok else text[-200:]


@case(
    "SIGTERM, then Ctrl-C, to a sequential grid (-m seed=0,1,2)",
    "exit 3, the remaining jobs not started, the sweep's grid.json says so",
)
def grid_stop(tmp: Path) -> tuple[bool, str]:
    seen = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        sweep = tmp / f"grid_stop_{sig.name}"
        proc = sacrl("-m", "seed=0,1,2", *TINY, "total_frames=200000", "ckpt_every=0",
                     f"hydra.sweep.dir={sweep}", cwd=tmp, wait=False)  # fmt: skip
        wait_for(sweep / "seed=0" / "metrics.csv")
        proc.send_signal(sig)
        proc.communicate(timeout=120)
        jobs = json.loads((sweep / "grid.json").read_text())["jobs"]
        states = [j["status"] for j in jobs]
        seen.append(proc.returncode == 3 and states == ["interrupted", "not started", "not started"]
                    and not (sweep / "seed=1").exists())  # fmt: skip
    return all(seen), f"stopped as one: {seen}"


@case(
    "a grid with a failed job and one with a diverged job",
    "exit 1 and 4; grid.md lists job, overrides, status, final eval",
)
def grid_failed(tmp: Path) -> tuple[bool, str]:
    seen = []
    for sweep_name, sweep_arg, code, state in (
        ("grid_failed", "offpolicy.batch_size=32,0", 1, "failed"),
        ("grid_diverged", "algo.lr=3e-4,1e30", 4, "diverged"),
    ):
        sweep = tmp / sweep_name
        out = sacrl("-m", *TINY, sweep_arg, f"hydra.sweep.dir={sweep}", cwd=tmp)
        table = (sweep / "grid.md").read_text() if (sweep / "grid.md").exists() else ""
        seen.append(out.returncode == code and f"| {state} |" in table and "| done |" in table)
    return all(seen), f"exit codes and summaries: {seen}"


@case(
    "joblib grid (n_jobs=2), one worker killed -9 mid-run",
    "that job recorded as killed, the other jobs finish",
)
def grid_killed_worker(tmp: Path) -> tuple[bool, str]:
    sweep = tmp / "grid_kill"
    proc = sacrl("-m", "seed=0,1,2", *TINY, "total_frames=3000", "hydra/launcher=joblib",
                 "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}", cwd=tmp, wait=False)  # fmt: skip  # noqa: E501
    wait_for(sweep / "seed=0" / "metrics.csv")
    lock = (sweep / "seed=0" / ".lock").read_text().split()
    if lock and lock[0] == "pid":
        os.kill(int(lock[1]), signal.SIGKILL)
    proc.communicate(timeout=600)
    jobs = (
        json.loads((sweep / "grid.json").read_text())["jobs"]
        if (sweep / "grid.json").exists()
        else []
    )  # noqa: E501
    states = [j["status"] for j in jobs]
    return states[:1] == ["killed"] and states[1:] == [
        "done",
        "done",
    ], f"exit {proc.returncode}, jobs {states}"  # noqa: E501


def _limited(limit: int):
    import resource

    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


@case(
    "a new run on a full disk, in a read-only folder, and under a file-size limit (ulimit -f)",
    "one line naming the file and the OS's reason, exit 1 or 2; status failed once it ran",
)
def unwritable(tmp: Path) -> tuple[bool, str]:
    seen, mounts = [], []
    try:
        for how, opts in (("full", "size=64k"), ("readonly", "ro,size=1m")):
            mnt = tmp / f"mnt_{how}"
            mnt.mkdir()
            if subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(mnt)]).returncode:
                return False, "not run: mount failed"
            mounts.append(mnt)
            if how == "full":
                (mnt / "filler").write_bytes(b"\0" * 60000)
            out = sacrl(*TINY, f"hydra.run.dir={mnt / 'run'}", cwd=tmp)
            seen.append(out.returncode in (1, 2) and one_line(out) and "cannot write" in out.stderr)
        run = tmp / "fsize"
        out = sacrl(*TINY, "offpolicy.buffer_size=100000", "total_frames=20000",
                    f"hydra.run.dir={run}", cwd=tmp, preexec_fn=_limited(300 << 10))  # fmt: skip
        status = run_status_of(run)
        seen.append(out.returncode == 1 and one_line(out) and "File too large" in out.stderr
                    and status == "failed")  # fmt: skip
    finally:
        for mnt in mounts:
            subprocess.run(["umount", str(mnt)], capture_output=True)
    return all(seen), f"full, read-only, file-size limit: {seen}"


@case(
    "offpolicy.buffer_size, algo.hidden_sizes or eval.episodes too large for memory",
    "one line naming the key and the sizes, exit 2, status failed",
)
def too_large(tmp: Path) -> tuple[bool, str]:
    seen = []
    for item in ("offpolicy.buffer_size=100000000000", "algo.hidden_sizes=[1000000,1000000]",
                 "env=ant eval.episodes=100000000"):  # fmt: skip
        run = tmp / f"large_{len(seen)}"
        out = sacrl(*TINY, *item.split(), f"hydra.run.dir={run}", cwd=tmp)
        key = item.split()[-1].split("=")[0]
        status = run_status_of(run)
        seen.append(out.returncode == 2 and one_line(out) and key in out.stderr
                    and "available" in out.stderr and status == "failed")  # fmt: skip
    return all(seen), f"refused up front: {seen}"


@case(
    "config.yaml invalid, empty or a list; a checkpoint of another algorithm; then resume",
    "one line naming the file, exit 2; a done run stays done",
)
def foreign_files(tmp: Path) -> tuple[bool, str]:
    import shutil

    seen = []
    for i, text in enumerate(("seed: [0\n", "", "- seed\n- 0\n")):
        run = _copy_of_reference(tmp, f"badyaml_{i}")
        (run / "config.yaml").write_text(text)
        out = sacrl(f"resume={run}", cwd=tmp)
        seen.append(out.returncode == 2 and one_line(out) and "config.yaml" in out.stderr)
    run, td3 = _copy_of_reference(tmp, "other_algo"), tmp / "td3"
    sacrl(*TINY, "algo=td3", f"hydra.run.dir={td3}", cwd=tmp)
    shutil.rmtree(run / "ckpt")
    shutil.copytree(td3 / "ckpt", run / "ckpt")
    out = sacrl(f"resume={run}", "total_frames=900", cwd=tmp)
    seen.append(out.returncode == 2 and one_line(out) and run_status_of(run) == "done")
    return all(seen), f"bad yaml x3, other algo: {seen}"


@case(
    "a seed group (runtime.seeds_per_process=2) with one seed's checkpoint damaged",
    "one line naming the seed folder and how to go on, exit 2; the other seed stays done",
)
def seed_group_damaged(tmp: Path) -> tuple[bool, str]:
    run = tmp / "group"
    sacrl(*TINY, "runtime.seeds_per_process=2", f"hydra.run.dir={run}", cwd=tmp)
    for name in ("last.pt", "prev.pt"):
        _damage(run / "seed1" / "ckpt" / name, "truncated")
    out = sacrl(f"resume={run}", "total_frames=900", cwd=tmp)
    done = run_status_of(run / "seed0") == "done"
    ok = out.returncode == 2 and one_line(out) and "seed1" in out.stderr and done
    return ok, f"exit {out.returncode}, seed0 still done: {done}: {out.stderr.strip()[-120:]}"


@case(
    "kill -9 mid-run, then resume",
    "resumes.jsonl records the frames the resume started from",
)
def resume_frames(tmp: Path) -> tuple[bool, str]:
    run = tmp / "killed_frames"
    proc = sacrl(*TINY, "total_frames=200000", "ckpt_every=100", f"hydra.run.dir={run}",
                 cwd=tmp, wait=False)  # fmt: skip
    wait_for(run / "ckpt" / "last.pt")
    proc.kill()
    proc.wait()
    out = sacrl(f"resume={run}", "total_frames=3000", cwd=tmp)
    entry = json.loads((run / "resumes.jsonl").read_text().splitlines()[-1])
    return out.returncode == 0 and isinstance(
        entry["frames"], int
    ), f"frames recorded: {entry['frames']}"  # noqa: E501


BAD = ["seed=-1", "algo.hidden_sizes=[0]", "algo.hidden_sizes=[-5]", "algo.hidden_sizes=[64,0]",
       "algo.hidden_sizes=abc", "algo.hidden_sizes=[32.5]", "runtime.threads=-1",
       "runtime.threads=abc",
       "eval.episodes=1.5", "algo.learn_alpha=maybe", "algo.target_entropy=abc",
       "env.kwargs.tolerance=-1", "offpolicy.frames_per_batch=5000", "offpolicy.utd_ratio=0",
       "algo.lr=-1",
       "env.max_episode_steps=0", "env.max_episode_steps=-1", "runtime.threads=0", "progress=maybe",
       "runtime.device=cpu:7", "+unknownkey=1", "+algo.lrr=1e-3", "total_frames=1.5",
       "offpolicy.frames_per_batch=2.5", "runtime.device=tpu", "total_frames=1020", "algo.lr=inf",
       "env=stairs env.kwargs.n_steps=0", "algo=td3 algo.policy_delay=1.5",
       "algo=es algo.population=7", "algo=redq runtime.seeds_per_process=2",
       "env=ant_3leg env.kwargs.disabled_legs=[5]", "+env.kwargs.tolerence=0.1",
       "logger=wandb +logger.wandb.projct=x", "logger=wandb logger.wandb.mode=on",
       "eval.every=100000", "offpolicy.batch_size=0", "algo.gamma=1.5",
       "eval_every=2500", "log_every=100", "eval_split=false"]  # fmt: skip
# Each item: the overrides of one run; the last one's key must be named.


@case(
    "bad values, one run each",
    "exit 2, one line naming the key, no traceback, under 2 s, no folder left",
)  # noqa: E501
def bad_values(tmp: Path) -> tuple[bool, str]:
    failing = []
    for i, item in enumerate(BAD):
        run = tmp / "bad" / f"case{i}"  # an override's brackets would not parse in a path
        start = time.perf_counter()
        try:
            out = sacrl(*TINY, *item.split(), f"hydra.run.dir={run}", cwd=tmp, timeout=60)
        except subprocess.TimeoutExpired:
            failing.append(f"{item} (still running after 60 s: killed)")
            continue
        took = time.perf_counter() - start
        key = item.split()[-1].lstrip("+").split("=")[0]
        good = out.returncode == 2 and one_line(out) and key in out.stderr
        if not good or took > 2.0 or (run / "config.yaml").exists() or run.exists():
            failing.append(f"{item} (exit {out.returncode}, {took:.1f} s"
                           f"{', folder left' if run.exists() else ''})")  # fmt: skip
    return not failing, f"{len(BAD) - len(failing)} of {len(BAD)} clean; " + "; ".join(failing)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--only", nargs="*", default=[], help="cases whose function name has a word")
    p.add_argument("--name", default="faults")
    args = p.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for name, expected, fn in CASES:
            if args.only and not any(w in fn.__name__ for w in args.only):
                continue
            start = time.perf_counter()
            try:
                passed, observed = fn(Path(scratch))
            except Exception as err:  # noqa: BLE001 - a case that crashes is a failed case
                passed, observed = False, f"the case crashed: {type(err).__name__}: {err}"
            took = time.perf_counter() - start
            print(f"{'PASS' if passed else 'FAIL'} {name}: {observed} ({took:.0f} s)", flush=True)
            rows.append({"case": name, "expected": expected, "observed": observed,
                         "pass": passed, "seconds": round(took, 1)})  # fmt: skip
    write(rows, args.name)
    return 0 if all(r["pass"] for r in rows) else 1


def write(rows: list[dict], name: str) -> None:
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(rows, indent=1))
    lines = [f"# Fault injection ({sum(r['pass'] for r in rows)} of {len(rows)} pass)", "",
             f"`python bench/faults.py` on {time.strftime('%Y-%m-%d')}; each case in a scratch "
             "folder, tiny Reacher runs.", "",
             "| case | expected | observed | pass |", "|---|---|---|---|"]  # fmt: skip
    for r in rows:
        observed = r["observed"].replace("|", "/")
        lines.append(
            f"| {r['case']} | {r['expected']} | {observed} | {'yes' if r['pass'] else 'NO'} |"
        )  # noqa: E501
    (RESULTS / f"{name}.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
