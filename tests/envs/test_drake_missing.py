"""Without pydrake, sacrl/DrakeReach-v0 registers and fails only when built, naming the extra."""

import importlib.util
import sys

import gymnasium as gym
import pytest


def test_module_imports_and_env_names_the_extra_without_pydrake(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "pydrake", None)  # `import pydrake` now raises ImportError
    # A fresh copy of the module, executed while pydrake is unimportable.
    spec = importlib.util.find_spec("sacrl.envs.drake_reach")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(ImportError, match=r"sacrl\[drake\]"):
        module.DrakeReachEnv()
    with pytest.raises(ImportError, match=r"sacrl\[drake\]"):
        gym.make(module.ENV_ID)
