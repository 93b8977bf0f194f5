"""Helpers shared by the tests: run-folder readers and float tolerances that follow from the
dtype and the number of steps compared (no test imports another test module)."""

from __future__ import annotations

import csv
import functools
import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.experimental.callback import Callback
from hydra.utils import instantiate
from tensordict import TensorDictBase

from sacrl import checkpoint as ckpt
from sacrl.app import config_dir

TIMING = {"wall_s"}

# Each step chains a few reductions (forward, backward, optimiser) whose rounding errors add;
# 8 covers that chain. It is the one constant here and it does not depend on the CPU.
CHAIN = 8


def rows(run_dir) -> list[dict[str, str]]:
    """metrics.csv without its timing columns."""
    with open(run_dir / "metrics.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def leaves(tree, prefix: str = "") -> Iterator[tuple[str, torch.Tensor]]:
    """Every tensor of a nested state dict, with its path, in a fixed order."""
    if isinstance(tree, torch.Tensor):
        yield prefix, tree
    elif isinstance(tree, Mapping):
        for key in sorted(tree, key=str):
            yield from leaves(tree[key], f"{prefix}/{key}")
    elif isinstance(tree, (list, tuple)):
        for i, item in enumerate(tree):
            yield from leaves(item, f"{prefix}[{i}]")


def algo_state(run_dir) -> dict[str, torch.Tensor]:
    """Every tensor of a run's algorithm state (networks, targets, temperature, optimiser)."""
    return dict(leaves(ckpt.load(run_dir / "ckpt" / ckpt.LAST)["algo"]))


def flat_params(run_dir) -> torch.Tensor:
    return torch.cat([t.flatten().float() for t in algo_state(run_dir).values()])


def rounding_tol(dtype: torch.dtype = torch.float32, *, steps: int = 1, terms: int = 1) -> dict:
    """rtol and atol (atol on the scale of values of order one) for two computations of the
    same quantity that differ only in summation order. Rounding errors are random in sign, so
    a sum of `terms` values is off by about sqrt(terms) * eps (Higham, Accuracy and Stability
    of Numerical Algorithms, 2nd ed., sec. 2.8), and `steps` sequential steps add theirs
    the same way."""
    tol = CHAIN * torch.finfo(dtype).eps * math.sqrt(steps * terms)
    return {"rtol": tol, "atol": tol}


def assert_trained_alike(
    actual: Mapping[str, torch.Tensor],
    expected: Mapping[str, torch.Tensor],
    *,
    steps: int,
    terms: int,
    lr: float,
    outliers: float = 1e-3,
) -> None:
    """Two training runs that differ only in summation order: every tensor agrees within
    rounding (relative to that tensor's largest entry), except a few entries. Those are
    weights whose gradient stays near zero: Adam divides it by its own running scale, so a
    rounding-sized change of the gradient can change the step by up to lr. Such an entry may
    drift like a random walk of `steps` such steps (lr * sqrt(steps)), and at most a fraction
    `outliers` of all entries may."""
    assert actual.keys() == expected.keys()
    rel = rounding_tol(next(iter(expected.values())).dtype, steps=steps, terms=terms)["rtol"]
    beyond, total = [], 0
    for key, want in expected.items():
        got, want = actual[key].double(), want.double()
        assert got.shape == want.shape, key
        diff = (got - want).abs()
        scale = want.abs().max()
        far = diff > rel * scale
        beyond += [(key, d) for d in diff[far].tolist()]
        total += want.numel()
        if far.any():
            worst = diff.max().item()
            assert worst <= lr * math.sqrt(steps), f"{key}: {worst:.3g} > lr*sqrt(steps)"
    many = f"{len(beyond)} of {total} entries beyond rounding: {beyond[:5]}"
    assert len(beyond) <= outliers * total, many


def assert_close_rounded(actual, expected, *, steps: int = 1, terms: int = 1, msg=None) -> None:
    """assert_close with rounding_tol; atol on the scale of the expected tensor's entries."""
    expected = torch.as_tensor(expected)
    tol = rounding_tol(expected.dtype, steps=steps, terms=terms)["rtol"]
    scale = expected.abs().max().item() if expected.numel() else 0.0
    torch.testing.assert_close(actual, expected, rtol=tol, atol=tol * scale, msg=msg)


COUNTS = ("frames", "episodes", "updates")


def assert_rows_close(got: list[dict], want: list[dict], *, steps: int, terms: int) -> None:
    """Two runs' metrics rows (``rows``' strings) that differ only in rounding: the same
    rows, keys and counters, a value where the other has one, and every number within
    ``rounding_tol`` of float32 (relative, or absolute on the scale of one)."""
    assert len(got) == len(want), (len(got), len(want))
    tol = rounding_tol(torch.float32, steps=steps, terms=terms)["rtol"]
    for g, w in zip(got, want, strict=True):
        assert g.keys() == w.keys()
        for key, value in w.items():
            if key in COUNTS or not value or not g[key]:
                assert g[key] == value, (key, g[key], value)
                continue
            a, b = float(g[key]), float(value)
            assert abs(a - b) <= tol * max(abs(b), 1.0), (g["frames"], key, a, b, tol)


def is_final_eval(row: Mapping[str, str]) -> bool:
    """The row a run writes at its budget: the final policy's evaluation, no training means."""
    trained = any(v for k, v in row.items() if k.startswith("train/"))
    return bool(row.get("eval/return_mean")) and not trained


def without_final_eval(rows_: list[dict], frames: int) -> list[dict]:
    """``rows_`` less the final evaluation a run that stopped at ``frames`` wrote (present)."""
    final = [r for r in rows_ if int(r["frames"]) == frames and is_final_eval(r)]
    assert len(final) == 1, f"no final evaluation at {frames}"
    return [r for r in rows_ if r is not final[0]]


def sacrl(*args: str, cwd: Path, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sacrl", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, **(env or {})},
        **kw,
    )


def sacrl_until_checkpoint(args: list[str], run_dir: Path, cwd: Path, frames: int = 300):
    """``python -m sacrl *args`` in the background, returned still running once its
    ``ckpt/last.pt`` holds at least ``frames`` (a test then kills it)."""
    proc = subprocess.Popen([sys.executable, "-m", "sacrl", *args], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline, seen = time.monotonic() + 240, 0
    while seen < frames and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        if (run_dir / "ckpt" / ckpt.LAST).exists():
            seen = ckpt.load(run_dir / "ckpt" / ckpt.LAST)["counters"]["frames"]
    if seen < frames:
        proc.kill()
        proc.wait()
        raise AssertionError(f"the run did not reach a checkpoint at {frames} frames")
    return proc


def assert_resumes_as_uninterrupted(run_dir: Path, whole_cfg, whole_dir: Path, cwd: Path) -> None:
    """Resume a killed ``run_dir`` to ``whole_cfg``'s budget: the same rows (those a kill left
    after the checkpoint are redone) and parameters as ``whole_cfg`` run without a stop."""
    from sacrl.run import train

    total = int(whole_cfg.total_frames)
    assert ckpt.load(run_dir / "ckpt" / ckpt.LAST)["counters"]["frames"] < total
    done = sacrl(f"resume={run_dir}", f"total_frames={total}", cwd=cwd)
    assert done.returncode == 0, done.stderr
    train(whole_cfg, whole_dir)
    assert rows(run_dir) == rows(whole_dir)
    a, b = algo_state(run_dir), algo_state(whole_dir)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


class ReturnRecorder(Callback):
    """A Hydra callback: writes what the task returned into the job's folder."""

    def on_job_end(self, config, job_return, **kwargs) -> None:
        import json

        out = Path(config.hydra.runtime.output_dir) / "returned.json"
        out.write_text(json.dumps(job_return.return_value))


class RecordingLogger:
    """A logger named only by ``_target_`` in a config: keeps every row it is given."""

    rows: list[dict] = []

    def __init__(self, run_dir, config, tag: str = ""):
        self.tag = tag

    def log(self, row, step: int) -> None:
        RecordingLogger.rows.append({"tag": self.tag, "step": step, **row})

    def close(self) -> None:
        pass


@functools.lru_cache(maxsize=64)
def algo_config(name: str, overrides: tuple[str, ...] = ()):
    """conf/algo/<name>.yaml as a run composes it, with ``algo.<override>``s."""
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={name}", *(f"algo.{o}" for o in overrides)])
    return cfg.algo


def build_algo(name: str, env, *overrides: str, seeds: int = 1, device="cpu", **kwargs):
    """The algorithm of conf/algo/<name>.yaml on ``env``'s shapes, as a run builds it:
    ``overrides`` as on the command line (``"loss.gamma=0.9"``), ``kwargs`` passed to the
    constructor over the YAML's values."""
    partial = instantiate(algo_config(name, tuple(overrides)), _convert_="all")
    return partial(env, device=device, seeds=seeds, **kwargs)


def update_once(algo, batch) -> TensorDictBase:
    """One update of a one-seed algorithm on ``batch``, its noise drawn from the global RNG
    as the loop draws it (right before the step); seed 0's outputs."""
    noise = algo.draw_noise(1, batch.shape[0])
    return algo.update([batch], [None if noise is None else noise[0]])[0]


def config_choices(group: str) -> list[str]:
    """The options of a config group: the YAML files in conf/<group>/."""
    return sorted(p.stem for p in (Path(config_dir()) / group).glob("*.yaml"))


ALGOS, ENVS, LOGGERS = config_choices("algo"), config_choices("env"), config_choices("logger")
OPTIONAL_ENVS = {"drake_reach": "pydrake", "drake_reach_as_report": "pydrake"}  # env -> package
