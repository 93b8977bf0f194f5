"""Deterministic evaluation: M episodes of the policy's mean action on a separate env.

Also the per-episode reduction of env infos (``env.info_keys``), shared by the evaluation
rows (``eval/<key>``) and the training rows (``train/<key>``). The command line that looks
at a trained policy is ``sacrl.evaluate``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.envs import DoubleToFloat, GymEnv, RewardSum, StepCounter
from torchrl.envs.utils import ExplorationType, set_exploration_type

MAX_EPISODE_STEPS = 100_000  # a safety net; episodes end through the env's own time limit
REDUCTIONS = ("max", "min", "last")  # over the steps of one episode


class EpisodeInfo:
    """Per-episode values of info keys over a stream of collector batches.

    ``max``/``min`` reduce over the episode's steps, ``last`` takes its final step. An
    episode can span batches, so the running value of each env's open episode carries over
    (and is saved with the loop for an exact resume).
    """

    def __init__(self, reductions: Mapping[str, str]):
        self.reductions = dict(reductions)
        self.carry: dict[str, torch.Tensor] = {}  # [envs], NaN = nothing open
        self.finished: dict[str, list[torch.Tensor]] = {k: [] for k in self.reductions}

    def add(self, batch: TensorDictBase) -> None:
        """``batch``: [time] or [envs, time], as a collector or a rollout returns it."""
        if not self.reductions:
            return
        batch = batch if batch.ndim == 2 else batch.unsqueeze(0)
        done = batch["next", "done"].reshape(batch.shape)
        for key, how in self.reductions.items():
            values = batch["next", key].reshape(batch.shape).float()
            if how == "last":
                self.finished[key].append(values[done])
            else:
                self._reduce(key, how, values, done)

    def _reduce(self, key: str, how: str, values: torch.Tensor, done: torch.Tensor) -> None:
        """Segmented max/min: episode j of env n is segment j of row n, one scatter for all."""
        n, t = values.shape
        seg = done.long().cumsum(1) - done.long()  # the step that ends an episode belongs to it
        ids = (seg + torch.arange(n).unsqueeze(1) * (t + 1)).flatten()
        out = torch.full((n * (t + 1),), float("nan"))
        out = out.scatter_reduce(0, ids, values.flatten(), "a" + how, include_self=False)
        out = out.view(n, t + 1)
        merge = torch.fmax if how == "max" else torch.fmin  # fmax/fmin skip NaN
        carry = self.carry.get(key, torch.full((n,), float("nan")))
        out[:, 0] = merge(out[:, 0], carry)
        ends = done.sum(1)
        self.finished[key].append(out[torch.arange(t + 1).unsqueeze(0) < ends.unsqueeze(1)])
        self.carry[key] = out[torch.arange(n), ends]

    def flush(self, prefix: str, maxima: bool = False) -> dict[str, float]:
        """``prefix/key``: the mean over episodes finished since the last flush; with
        ``maxima``, also ``prefix/key_max``, the best episode, for keys reduced by max."""
        row = {}
        for key, parts in self.finished.items():
            values = torch.cat(parts) if parts else torch.empty(0)
            if values.numel():
                row[f"{prefix}/{key}"] = values.double().mean().item()
                if maxima and self.reductions[key] == "max":
                    row[f"{prefix}/{key}_max"] = values.max().item()
            parts.clear()
        return row

    def state_dict(self) -> dict:
        finished = {k: list(v) for k, v in self.finished.items()}
        return {"carry": dict(self.carry), "finished": finished}

    def load_state_dict(self, state: dict, open_episodes: bool = True) -> None:
        """``open_episodes=False``: the env starts new episodes, drop the running values."""
        self.carry = dict(state["carry"]) if open_episodes else {}
        self.finished = {k: list(state["finished"].get(k, [])) for k in self.reductions}


@torch.no_grad()
def evaluate(
    env, policy, episodes: int, seed: int, info_keys: Mapping[str, str] | None = None
) -> dict[str, float]:
    """Mean, std, min, max return and mean length over ``episodes`` episodes, plus, for each
    of ``info_keys``, the mean per-episode value (``eval/<key>``; for a max-reduced key also
    the best episode's, ``eval/<key>_max``).

    The env is reseeded with ``seed`` each time, so every evaluation point sees the same
    start states (lower variance across points, and exact on resume). An env built by
    ``sacrl.envs.make_env`` with a policy of one module on ``observation`` is stepped
    directly (``direct_episode``: the same numbers as TorchRL's rollout, at a fraction of
    its cost); any other pair goes through ``env.rollout``.
    """
    keys = dict(info_keys or {})
    env.set_seed(seed)
    episode = direct_episode if steps_directly(env, policy) else rollout_episode
    returns, lengths = [], []
    info = EpisodeInfo(keys)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(episodes):
            episode_return, length, steps = episode(env, policy, list(keys))
            returns.append(episode_return)
            lengths.append(length)
            info.add(steps)
    r = torch.tensor(returns, dtype=torch.float32).double()
    return {
        "eval/return_mean": r.mean().item(),
        "eval/return_std": r.std(unbiased=False).item(),
        "eval/return_min": r.min().item(),
        "eval/return_max": r.max().item(),
        "eval/length_mean": torch.tensor(lengths, dtype=torch.float64).mean().item(),
        **info.flush("eval", maxima=True),
    }


def rollout_episode(env, policy, keys: list[str]) -> tuple[float, int, TensorDictBase]:
    """One episode through TorchRL: its return (the float32 running sum of ``RewardSum``),
    its length and its steps (for ``EpisodeInfo``)."""
    td = env.rollout(MAX_EPISODE_STEPS, policy, break_when_any_done=True)
    return td["next", "episode_reward"][-1].sum().item(), int(td["next", "step_count"][-1]), td


def steps_directly(env, policy) -> bool:
    """Whether ``direct_episode`` gives this pair's rollout: ``env`` is ``make_env``'s (one
    gymnasium env under float32 observations, a step counter and a return sum) and
    ``policy`` one plain module from ``observation`` to ``action``."""
    base = getattr(env, "base_env", None)
    transforms = [type(t) for t in getattr(env, "transform", ())]
    return (
        isinstance(base, GymEnv)
        and not base.batch_size
        and base.wrapper_frame_skip == 1
        and transforms == [DoubleToFloat, StepCounter, RewardSum]
        and env.transform[1].max_steps is None
        and type(policy) is TensorDictModule
        and list(policy.in_keys) == ["observation"]
        and list(policy.out_keys) == ["action"]
    )


def direct_episode(env, policy, keys: list[str]) -> tuple[float, int, TensorDictBase]:
    """``rollout_episode`` on the gymnasium env under ``env``, without TorchRL's per-step
    tensordicts: the same reset, float32 observations, actions, float32 rewards summed in
    float32 and step infos read as float32 (``ScalarInfoReader``), so the same numbers."""
    gym_env, act = env.base_env._env, policy.module
    obs, _ = gym_env.reset()
    total, dones, values = np.float32(0.0), [], {k: [] for k in keys}
    for _ in range(MAX_EPISODE_STEPS):
        action = act(torch.as_tensor(obs).to(torch.float32))
        obs, reward, terminated, truncated, step_info = gym_env.step(action.numpy())
        total = total + np.float32(reward)
        for key in keys:
            values[key].append(np.float32(step_info.get(key, 0.0)))
        done = bool(terminated) or bool(truncated)
        dones.append(done)
        if done:
            break
    nxt = {key: torch.tensor(np.array(v, dtype=np.float32)) for key, v in values.items()}
    steps = TensorDict({"next": {"done": torch.tensor(dones), **nxt}}, [len(dones)])
    return float(total), len(dones), steps
