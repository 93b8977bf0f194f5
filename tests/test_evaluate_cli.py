"""``python -m sacrl.evaluate``: a checkpoint's policy evaluated as in training, and videos;
``eval.video=true`` videos during training."""

from __future__ import annotations

import json

import imageio.v3 as iio
import pytest

from sacrl.errors import ConfigError
from sacrl.evaluate import main
from sacrl.run import train
from tests.conftest import make_cfg, metrics_rows


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("run")
    train(make_cfg("eval.video=true", "eval.video_size=[96,64]"), path)
    return path


def test_last_checkpoint_reproduces_the_runs_final_evaluation(run_dir):
    assert main([str(run_dir), "episodes=2"]) == 0  # TINY: eval.episodes=2 at frame 300
    summary = json.loads((run_dir / "eval" / "last" / "evaluation.json").read_text())
    final = [r for r in metrics_rows(run_dir) if r["eval/return_mean"]][-1]
    assert summary["checkpoint_frames"] == int(final["frames"]) == 300
    assert summary["stats"]["eval/return_mean"] == pytest.approx(float(final["eval/return_mean"]))
    assert summary["stats"]["eval/return_std"] == pytest.approx(float(final["eval/return_std"]))


def test_video_is_a_playable_mp4_of_one_episode(run_dir, tmp_path):
    args = [str(run_dir), "episodes=1", "video=true", "video_episodes=2", "width=128"]
    assert main([*args, "height=96", f"out={tmp_path}"]) == 0
    summary = json.loads((tmp_path / "evaluation.json").read_text())
    assert len(summary["videos"]) == 2
    for video in summary["videos"]:
        frames = iio.imread(video["path"])
        assert frames.shape == (video["frames"], 96, 128, 3)
        assert video["frames"] == 51  # Reacher: 50 steps after the reset frame
        assert frames.std() > 0  # not a blank picture


def test_training_writes_an_eval_video_per_evaluation(run_dir):
    eval_frames = [int(r["frames"]) for r in metrics_rows(run_dir) if r["eval/return_mean"]]
    videos = sorted((run_dir / "videos").glob("eval_*.mp4"))
    assert [int(v.stem.split("_")[1]) for v in videos] == eval_frames
    assert iio.imread(videos[-1]).shape[1:] == (64, 96, 3)


def test_bad_arguments_name_the_key(run_dir, tmp_path, capsys):
    assert main([str(run_dir), "episodes=zero"]) == 2
    assert "episodes=zero" in capsys.readouterr().err
    assert main([str(run_dir), "colour=red"]) == 2
    assert "'colour=red'" in capsys.readouterr().err
    assert main([str(tmp_path)]) == 2
    assert "not a sacrl run folder" in capsys.readouterr().err


def test_env_at_a_checkpoint_has_the_legs_disabled_only_after_the_switch():
    from sacrl.evaluate import env_at

    env = make_cfg("env=ant_3leg", "env.disable_at.frames=1000").env
    assert env_at(env, {"frames": 999, "episodes": 0})["kwargs"]["disabled_legs"] == []
    assert env_at(env, {"frames": 1000, "episodes": 0})["kwargs"]["disabled_legs"] == [1]
    start = make_cfg("env=ant_3leg").env  # disabled from the start
    assert env_at(start, {"frames": 0, "episodes": 0})["kwargs"]["disabled_legs"] == [1]


def test_help_prints_the_usage_instead_of_taking_it_for_a_run_folder(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "sacrl.evaluate", "--help"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0 and "usage" not in out.stderr
    assert "python -m sacrl.evaluate" in out.stdout and "episodes" in out.stdout
    assert not (tmp_path / "--help").exists()


def test_a_grid_jobs_folder_whose_name_holds_equals_is_the_run_folder(tmp_path):
    from sacrl.evaluate import parse_args

    job = tmp_path / "algo=td3,seed=1"
    job.mkdir()
    run_dir, options = parse_args([str(job), "episodes=2"])
    assert run_dir == job and options["episodes"] == 2
    with pytest.raises(ConfigError, match="usage"):
        parse_args(["episodes=2"])  # no folder first
