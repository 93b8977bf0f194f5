"""``algo.precision`` went in issue 39 (bf16 learned less on Ant SAC, studies/bf16_parity):
every update is fp32. A run folder written before, whose config.yaml holds
``algo.precision: fp32``, is a run of this sacrl: it resumes and evaluates. One that trained
in bf16 cannot continue as it ran: its resume is refused in one line naming the key, and
its policy (which acted in fp32) still evaluates."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from sacrl import evaluate
from sacrl.errors import ConfigError
from sacrl.resuming import read_config, resumed_config, without_retired
from sacrl.run import train
from sacrl.schema import validate
from tests.conftest import make_cfg, metrics_rows


def with_precision(run_dir, value: str) -> None:
    """Put ``algo.precision: value`` into the folder's config.yaml, as sacrl 0.3-dev wrote it."""
    cfg = OmegaConf.load(run_dir / "config.yaml")
    cfg.algo.precision = value
    OmegaConf.save(cfg, run_dir / "config.yaml")


def test_only_the_value_every_run_now_has_is_dropped():
    assert without_retired({"algo": {"lr": 1e-3, "precision": "fp32"}}) == {"algo": {"lr": 1e-3}}
    assert without_retired({"algo": {"precision": "bf16"}}) == {"algo": {"precision": "bf16"}}
    assert without_retired({"seed": 0}) == {"seed": 0}  # ES's and old configs: no algo key


def test_an_fp32_folder_of_before_resumes_and_a_bf16_one_is_refused(tmp_path):
    run_dir = tmp_path / "run"
    train(make_cfg("algo=td3", "total_frames=150"), run_dir)
    with_precision(run_dir, "fp32")
    assert "precision" not in read_config(run_dir / "config.yaml").algo
    train(resumed_config(run_dir, ["total_frames=300"]), run_dir)
    assert metrics_rows(run_dir)[-1]["frames"] == "300"

    with_precision(run_dir, "bf16")
    cfg = resumed_config(run_dir, ["total_frames=450"])
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert str(err.value).startswith(
        "algo.precision=bf16 is invalid: algo.precision was removed (bf16 was faster, but SAC "
        "learned less with it on Ant"
    )
    assert "\n" not in str(err.value)
    _, options = evaluate.parse_args([str(run_dir), "episodes=1"])
    summary = evaluate.run(run_dir, options)  # its policy acted in fp32: it evaluates
    assert summary["episodes"] == 1 and summary["checkpoint_frames"] == 300
