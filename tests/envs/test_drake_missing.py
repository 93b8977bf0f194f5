"""Without pydrake, sacrl/DrakeReach-v0 registers and fails only when built, naming the extra."""

import importlib.util
import os
import subprocess
import sys

import gymnasium as gym
import pytest

WORKS = r"pip install drake \(in a sacrl checkout: pip install -e '\.\[drake\]'\)"


def test_module_imports_and_env_names_the_extra_without_pydrake(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pydrake", None)  # `import pydrake` now raises ImportError
    # A fresh copy of the module, executed while pydrake is unimportable.
    spec = importlib.util.find_spec("sacrl.envs.drake_reach")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(ImportError, match=WORKS):
        module.DrakeReachEnv()
    with pytest.raises(ImportError, match=WORKS):
        gym.make(module.ENV_ID)


def test_a_run_without_pydrake_stops_with_one_line_that_works(tmp_path):
    """A stand-in pydrake that fails to import, first on the path: the run ends with one line
    (exit 2) naming a command that installs it, not a traceback."""
    fake = tmp_path / "fake" / "pydrake"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('no pydrake here')\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "fake")}
    args = [
        "env=drake_reach",
        "total_frames=100",
        "offpolicy.init_random_frames=50",
        "eval.every=50",
    ]
    out = subprocess.run(
        [sys.executable, "-m", "sacrl", *args, "progress=false", "runtime.threads=1"],
        cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr and "pip install drake" in out.stderr
    assert len(out.stderr.strip().splitlines()) <= 2, out.stderr
