"""``sacrl.video``: a video's frames go to the MP4 as they are drawn, with a bar and a summary
line when asked (none off a terminal), and its MuJoCo frames are ``render()``'s pixels."""

from __future__ import annotations

import re

import gymnasium as gym
import imageio.v3 as iio
import numpy as np
import pytest
from torchrl.envs.utils import RandomPolicy

from sacrl import video
from sacrl.envs import make_env
from sacrl.evaluate import parse_args
from tests.conftest import make_cfg


def reacher(steps: int = 9):
    return make_cfg("env=reacher", f"env.max_episode_steps={steps}").env


def test_video_has_every_frame_at_its_size_and_a_summary_line(tmp_path, capsys):
    policy = RandomPolicy(make_env(reacher(), seed=0).action_spec)
    path, _, frames = video.record(reacher(), policy, 3, tmp_path / "v.mp4", 64, 48, True)
    assert frames == 10  # the reset's frame and one a step
    assert iio.imread(path).shape == (10, 48, 64, 3)
    err = capsys.readouterr().err
    assert re.search(rf"sacrl\.video: {re.escape(str(path))}: 10 frames in [\d.]+ s \(", err)
    assert "v.mp4: 100%" in err  # the bar, at its end: total = the time limit's frames


def test_off_a_terminal_the_default_says_nothing(tmp_path, capsys):
    policy = RandomPolicy(make_env(reacher(4), seed=0).action_spec)
    for progress in (None, False):  # None: on a terminal only; pytest's stderr is not one
        _, _, frames = video.record(reacher(4), policy, 3, tmp_path / "v.mp4", 32, 32, progress)
        assert frames == 5
    assert capsys.readouterr().err == ""


def test_evaluate_takes_progress_auto_true_or_false():
    assert parse_args(["run"])[1]["progress"] is None
    assert parse_args(["run", "progress=auto"])[1]["progress"] is None
    assert parse_args(["run", "progress=true"])[1]["progress"] is True
    assert parse_args(["run", "progress=no"])[1]["progress"] is False


@pytest.mark.parametrize("env_id", ["Reacher-v5", "sacrl/AntLegs-v0"])
def test_frames_are_renders_pixels_with_two_envs_drawing_in_turn(env_id):
    """The reader draws through gymnasium's viewer (its private ``_get_viewer``): this fails
    loudly if gymnasium's picture and sacrl's part ways. Two envs alternate, each with its
    own GL context, as an evaluation env and a video env can."""
    envs = [gym.make(env_id, render_mode="rgb_array", width=80, height=60) for _ in range(2)]
    readers = [video.frame_reader(env) for env in envs]
    for seed, env in enumerate(envs):
        env.reset(seed=seed)
        env.action_space.seed(seed)
    for _ in range(3):
        for env, read in zip(envs, readers, strict=True):
            env.step(env.action_space.sample())
            ours = read().copy()
            np.testing.assert_array_equal(ours, env.render())
            assert ours.shape == (60, 80, 3) and ours.std() > 0
    frames = [read().copy() for read in readers]
    assert not np.array_equal(*frames)  # each drew its own env
    for env in envs:
        env.close()


def test_ants_picture_is_gymnasiums_but_for_the_shadow_maps_edges():
    """The one change from gymnasium's default picture: a 2048-pixel shadow map for 4096."""

    def frames(reader) -> np.ndarray:
        env = gym.make("sacrl/AntLegs-v0", render_mode="rgb_array", width=160, height=120)
        env.reset(seed=0)
        env.action_space.seed(0)
        read = reader(env)  # the viewer made after the reset, as record_rollout makes it
        out = [read().copy()]
        for _ in range(3):
            env.step(env.action_space.sample())
            out.append(read().copy())
        shadow = env.unwrapped.model.vis.quality.shadowsize
        env.close()
        return np.stack(out), shadow

    (theirs, default), (ours, shadow) = frames(lambda env: env.render), frames(video.frame_reader)
    assert (default, shadow) == (4096, video.SHADOW_SIZE) == (4096, 2048)
    differ = np.abs(ours.astype(int) - theirs).max(-1) > 0
    assert 0 < differ.mean() < 0.005
