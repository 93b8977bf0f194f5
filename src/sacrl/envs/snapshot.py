"""Save and restore a running env mid-episode, so a resumed run continues the same episode.

An env may define ``get_snapshot()``/``set_snapshot(state)`` itself; MuJoCo envs get a copy
of their whole ``MjData`` (derived quantities included, which some rewards read before
stepping), so the continued episode is bit-identical.
Wrappers' step counters (``TimeLimit``) and the env's numpy RNG come along.
"""

from __future__ import annotations

import copy

import mujoco


def gym_env(torchrl_env):
    """The gymnasium env (with its wrappers) under a TorchRL env of ``make_env``: the one
    place that reads TorchRL's private ``GymEnv._env`` (tests/envs/test_factory.py fails
    loudly if TorchRL renames it)."""
    base = torchrl_env
    while hasattr(base, "base_env"):
        base = base.base_env
    return base._env


def _wrappers(env):
    while hasattr(env, "env"):
        yield env
        env = env.env


def snapshot(torchrl_env) -> dict | None:
    """The env's state, or None when it cannot be captured (resume then starts a new episode)."""
    return snapshot_gym(gym_env(torchrl_env))


def restore(torchrl_env, state: dict) -> None:
    restore_gym(gym_env(torchrl_env), state)


def snapshot_gym(gym_env) -> dict | None:
    """``snapshot`` of a gymnasium env (its wrappers' step counters included)."""
    inner = gym_env.unwrapped
    if hasattr(inner, "get_snapshot"):
        core = inner.get_snapshot()
    elif hasattr(inner, "model") and hasattr(inner, "data"):
        core = {"mjdata": copy.copy(inner.data)}
    else:
        return None
    elapsed = [getattr(w, "_elapsed_steps", None) for w in _wrappers(gym_env)]
    rng = copy.deepcopy(inner.np_random.bit_generator.state)
    return {"core": core, "elapsed": elapsed, "np_random": rng}


def restore_gym(gym_env, state: dict) -> None:
    inner = gym_env.unwrapped
    if hasattr(inner, "set_snapshot"):
        inner.set_snapshot(state["core"])
    else:
        mujoco.mj_copyData(inner.data, inner.model, state["core"]["mjdata"])
    for wrapper, elapsed in zip(_wrappers(gym_env), state["elapsed"], strict=True):
        if elapsed is not None:
            wrapper._elapsed_steps = elapsed
    inner.np_random.bit_generator.state = state["np_random"]
