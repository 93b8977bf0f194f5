"""Env infos in the metrics (issue 4): read by TorchRL's info reader with declared specs,
reduced per episode (max/min over its steps, or the last step) for eval/ and train/ rows."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import RandomPolicy, check_env_specs

from sacrl.envs import make_env
from sacrl.errors import ConfigError
from sacrl.evaluation import EpisodeInfo, evaluate
from sacrl.run import train
from sacrl.schema import validate
from tests.conftest import make_cfg, metrics_rows
from tests.helpers import ENVS, OPTIONAL_ENVS


@pytest.mark.parametrize("env", ENVS)
def test_check_env_specs_with_info_keys(env):
    if env in OPTIONAL_ENVS:
        pytest.importorskip(OPTIONAL_ENVS[env])
    cfg = make_cfg(f"env={env}").env
    torchrl_env = make_env(cfg, seed=0)
    check_env_specs(torchrl_env)
    td = torchrl_env.rollout(3)
    for key in cfg.get("info_keys") or {}:
        assert td["next", key].shape == (3,) and td["next", key].dtype == torch.float32


def batch(values, dones) -> TensorDict:
    v = torch.tensor(values, dtype=torch.float32)
    d = torch.tensor(dones, dtype=torch.bool).unsqueeze(-1)
    return TensorDict({"next": {"x": v, "done": d}}, batch_size=v.shape)


def test_episode_max_carries_over_batches_and_workers():
    info = EpisodeInfo({"x": "max"})
    # two workers: worker 0 ends an episode at step 1, worker 1 at step 3
    info.add(batch([[1, 5, 2, 0], [3, 1, 1, 7]], [[0, 1, 0, 0], [0, 0, 0, 1]]))
    # worker 0's open episode (max 2 so far) ends at step 0; another one ends at step 3
    info.add(batch([[1, 1, 0, 9], [2, 0, 0, 0]], [[1, 0, 0, 1], [0, 1, 0, 0]]))
    assert sorted(torch.cat(info.finished["x"]).tolist()) == [2, 2, 5, 7, 9]
    assert info.flush("train", maxima=True) == {"train/x": 5.0, "train/x_max": 9.0}
    assert info.flush("train") == {}  # nothing finished since


def test_episode_last_and_min_on_one_env():
    last, low = EpisodeInfo({"x": "last"}), EpisodeInfo({"x": "min"})
    for info in (last, low):
        info.add(batch([4, 2, 3, 5], [0, 0, 1, 0]))
        info.add(batch([1, 6], [0, 1]))
    assert last.flush("eval", maxima=True) == {"eval/x": 4.5}  # 3 and 6; no max for last
    assert low.flush("eval") == {"eval/x": 1.5}  # 2 and min(5, 1, 6)


def test_stairs_sac_logs_highest_step_and_success(tmp_path):
    """Report 004's SAC experiment at tiny scale; eval/stair_step is the mean highest step."""
    cfg = make_cfg(
        "+experiment=stairs_sac",
        "env.max_episode_steps=50",
        "eval.episodes=2",
        "total_frames=200",
        "eval.every=100",
    )
    train(cfg, tmp_path)
    table = metrics_rows(tmp_path)
    evals = [r for r in table if r["eval/return_mean"]]
    assert [int(r["frames"]) for r in evals] == [100, 200]
    for row in evals:
        assert 0 <= float(row["eval/stair_step"]) <= float(row["eval/stair_step_max"]) <= 10
        assert float(row["eval/reached_target"]) in (0.0, 0.5, 1.0)
    assert any(r["train/stair_step"] for r in table)  # training episodes of 50 frames ended


def test_drake_eval_logs_success_rate_and_final_distance():
    pytest.importorskip("pydrake")
    env = make_env(make_cfg("env=drake_reach", "env.max_episode_steps=5").env, seed=0)
    policy, keys = RandomPolicy(env.action_spec), make_cfg("env=drake_reach").env.info_keys
    torch.manual_seed(0)
    stats = evaluate(env, policy, episodes=2, seed=1, info_keys=keys)
    torch.manual_seed(0)  # the same episodes again, by hand
    env.set_seed(1)
    episodes = [env.rollout(100, policy, break_when_any_done=True) for _ in range(2)]
    final = torch.stack([td["next", "distance"][-1] for td in episodes])
    assert stats["eval/distance"] == pytest.approx(final.double().mean().item())
    assert stats["eval/is_success"] in (0.0, 0.5, 1.0)


def test_bad_reduction_names_the_key():
    with pytest.raises(ConfigError, match=r"^env.info_keys.stair_step='mean'"):
        validate(make_cfg("env=stairs", "env.info_keys.stair_step=mean"))
