"""``python -m sacrl`` as a user types it: from any directory, Ctrl-C/SIGTERM, resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from omegaconf import open_dict

from sacrl import checkpoint as ckpt
from sacrl.app import config_dir
from sacrl.cli import unknown_key
from tests.conftest import TINY, make_cfg
from tests.helpers import sacrl

REPO = Path(__file__).resolve().parents[1]


def test_runs_from_another_directory_and_says_where(tmp_path):
    out = sacrl(*TINY, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "results in" in out.stdout
    run_dir = Path(out.stdout.split("results in")[-1].splitlines()[0].strip())
    assert run_dir.is_relative_to(tmp_path / "outputs")
    assert (run_dir / "metrics.csv").exists() and (run_dir / ".hydra" / "config.yaml").exists()
    assert f"next: python -m sacrl.report {run_dir}" in out.stdout  # what to do with it
    assert "Callback" not in out.stderr and not (tmp_path / "outputs" / "multirun").exists()


def test_a_misspelt_key_gets_one_line_with_the_key_it_meant(tmp_path):
    for typo, meant in (("total_frame=5000", "total_frames?"), ("evall.every=5", "eval.every?")):
        out = sacrl(typo, cwd=tmp_path)
        assert out.returncode == 2 and out.stderr.strip().endswith(f"did you mean {meant}")
        assert len(out.stderr.strip().splitlines()) == 1 and not (tmp_path / "outputs").exists()


# A misspelt key inside a node; an algo's keys are those of the chosen algo.
NESTED_TYPOS = [
    (["eval.everyy=100"], "eval.every"),
    (["offpolicy.batch_sise=64"], "offpolicy.batch_size"),
    (["algo.lrr=1e-3"], "algo.lr"),
    (["algo=td3", "algo.policy_delays=3"], "algo.policy_delay"),
    (["env.kwargs.tolerence=0.1"], "env.kwargs.tolerance"),
]


@pytest.mark.parametrize("args,meant", NESTED_TYPOS, ids=[a[-1] for a, _ in NESTED_TYPOS])
def test_a_misspelt_nested_key_gets_one_line_not_hydras_advice(args, meant, tmp_path):
    out = sacrl(*args, cwd=tmp_path)
    assert out.returncode == 2
    typo = args[-1]
    assert out.stderr.startswith(f"sacrl: error: {typo} is invalid: ")
    assert out.stderr.strip().endswith(f"did you mean {meant}?")
    assert len(out.stderr.strip().splitlines()) == 1 and not out.stdout
    assert "Hydra" not in out.stderr and "append to your config" not in out.stderr
    assert not (tmp_path / "outputs").exists()


def test_the_key_check_reads_the_composed_config_and_the_schema():
    conf = Path(config_dir())
    assert unknown_key(TINY, conf) is None and unknown_key(["+algo.lrr=1e-3"], conf) is None
    assert unknown_key(["algo=nope", "algo.lr=1"], conf) is None  # Hydra lists the choices
    grid = unknown_key(["-m", "algo=es,sac", "algo.workers=2"], conf)  # sac's job lacks it
    assert grid.startswith("algo.workers=2 is invalid: algo.workers is not a key of algo=sac")
    unset = unknown_key(["env.kwargs.reward_dist_weight=2"], conf)  # a kwarg conf/ leaves out
    assert unset.endswith("add it with +env.kwargs.reward_dist_weight=2")
    resume = ["resume=outputs/x", "algo.workers=2"]  # the saved run's keys: resuming checks
    assert unknown_key(resume, conf) is None
    assert unknown_key(["resume=x", "evall.every=3"], conf).endswith("did you mean eval.every?")
    assert "(the keys of eval: every, episodes" in unknown_key(["eval.zzz=1"], conf)


@pytest.mark.parametrize("value", ["csv", "[csv,tensorboard]"])
def test_logger_csv_says_metrics_csv_is_always_written(value, tmp_path):
    out = sacrl(f"logger={value}", cwd=tmp_path)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    assert out.stderr.startswith(f"sacrl: error: logger={value} is invalid: metrics.csv is "
                                 "always written")  # fmt: skip
    assert "tensorboard or wandb beside it" in out.stderr and not (tmp_path / "outputs").exists()
    if value != "csv":
        assert out.stderr.strip().endswith("use logger=tensorboard")


def test_an_old_run_folder_with_the_csv_logger_resumes(tmp_path):
    """A folder written while logger=csv was the default (``logger: {csv: {}}``) resumes."""
    from sacrl.run import train

    run_dir = tmp_path / "run"
    cfg = make_cfg()
    with open_dict(cfg):
        cfg.logger = {"csv": {}}
    assert train(cfg, run_dir)["status"] == "done"
    assert "csv: {}" in (run_dir / "config.yaml").read_text()
    out = sacrl(f"resume={run_dir}", "total_frames=400", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "done after 400 frames" in out.stdout


def test_unknown_algo_lists_the_choices(tmp_path):
    out = sacrl("algo=nope", cwd=tmp_path)
    assert out.returncode != 0
    assert "Could not find 'algo/nope'" in out.stderr and "sac" in out.stderr


def test_bad_value_exits_with_the_key(tmp_path):
    out = sacrl(*TINY, "algo.gamma=2", cwd=tmp_path)
    assert out.returncode == 2
    assert "algo.gamma=2" in out.stderr and "Traceback" not in out.stderr


def test_sigterm_leaves_a_loadable_checkpoint_then_resume_finishes(tmp_path):
    run_dir = tmp_path / "run"
    args = [*TINY, "total_frames=200000", "ckpt_every=0", f"hydra.run.dir={run_dir}"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "sacrl", *args],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 120
    while not (run_dir / "metrics.csv").exists() and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 3, stderr  # interrupted
    assert "interrupted" in stdout
    state = ckpt.load(run_dir / "ckpt" / ckpt.LAST)
    frames = state["counters"]["frames"]
    assert 100 <= frames < 200000
    out = sacrl(f"resume={run_dir}", f"total_frames={frames + 100}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert f"done after {frames + 100} frames" in out.stdout
    assert ckpt.load(run_dir / "ckpt" / ckpt.LAST)["counters"]["frames"] == frames + 100


def test_wheel_carries_conf_and_runs_from_it(tmp_path):
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(REPO)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stderr
    wheel = next(tmp_path.glob("sacrl-*.whl"))
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        assert "sacrl/conf/config.yaml" in names and "sacrl/conf/algo/sac.yaml" in names
        zf.extractall(tmp_path / "site")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {"PYTHONPATH": str(tmp_path / "site")}
    where = subprocess.run(
        [sys.executable, "-c", "import sacrl.app as a; print(a.config_dir())"],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        env={**os.environ, **env},
    )
    assert where.stdout.strip() == str(tmp_path / "site" / "sacrl" / "conf")
    out = sacrl("env=ant", "--cfg", "job", cwd=elsewhere, env=env)
    assert out.returncode == 0, out.stderr
    assert "id: sacrl/AntLegs-v0" in out.stdout


def test_two_runs_started_in_the_same_second_get_their_own_folders(tmp_path):
    procs = [
        subprocess.Popen([sys.executable, "-m", "sacrl", *TINY, f"seed={s}"], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for s in (1, 2)
    ]  # fmt: skip
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in outs]
    folders = [Path(out.split("results in")[-1].splitlines()[0].strip()) for out, _ in outs]
    assert folders[0] != folders[1]
    for folder, seed in zip(folders, (1, 2), strict=True):
        assert f"seed: {seed}\n" in (folder / "config.yaml").read_text()


def test_the_log_is_plain_text_and_names_the_seed_and_folder_first(tmp_path):
    out = sacrl(*TINY, "seed=7", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "\033[" not in out.stdout + out.stderr  # no ANSI colour codes from TorchRL
    assert out.stdout.splitlines()[0].startswith("sacrl: run folder ")
    run_dir = Path(out.stdout.split("results in")[-1].splitlines()[0].strip())
    log = (run_dir / "app.log").read_text()
    assert "\033[" not in log and "seed 7, frames 150: eval return" in log


ES_CLI = ["algo=es", "env=reacher", "algo.population=6", "algo.hidden_sizes=[8,8]",
          "eval.every=600", "algo.workers=1", "eval.episodes=1",
          "ckpt_every=0"]  # fmt: skip


def test_a_resume_sets_a_key_that_the_default_groups_lack(tmp_path):
    """Hydra composes the command line with the default groups (algo=sac, which has no
    ``workers``) before sacrl reads the run's own config: ES's ``algo.workers`` still resumes."""
    run_dir = tmp_path / "run"
    first = sacrl(*ES_CLI, "total_frames=600", f"hydra.run.dir={run_dir}", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    out = sacrl(f"resume={run_dir}", "algo.workers=2", "total_frames=1200", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "done after 1200 frames" in out.stdout
    resumes = (run_dir / "resumes.jsonl").read_text()
    assert '"algo.workers": [1, 2]' in resumes and '"total_frames": [600, 1200]' in resumes
    group = sacrl(f"resume={run_dir}", "algo=td3", cwd=tmp_path)
    assert group.returncode == 2 and "keeps its config groups" in group.stderr


def test_a_grid_jobs_folder_resumes_and_branches_without_quotes(tmp_path):
    """Grid job folders are named by their overrides (``algo=sac,seed=0``): Hydra would read
    the comma as a sweep, so sacrl quotes a resume=/branch= value that names a folder."""
    from sacrl.app import quoted_folders

    job = tmp_path / "g" / "algo=sac,seed=0"
    out = sacrl(*TINY, f"hydra.run.dir='{job}'", cwd=tmp_path)  # quoted: Hydra's grammar
    assert out.returncode == 0, out.stderr[-2000:]
    out = sacrl(f"resume={job}", "total_frames=400", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"results in {job}" in out.stdout
    assert quoted_folders([f"branch={job}@300", "seed=0,1", "resume=auto"]) == [
        f"branch='{job}@300'", "seed=0,1", "resume=auto"]  # fmt: skip
