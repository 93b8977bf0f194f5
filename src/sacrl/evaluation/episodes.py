"""How an evaluation's episodes run, and their statistics: M episodes of the policy's mean
action on a separate env, through TorchRL (``rollout_episode``), straight on the gymnasium
env under it (``direct_episode``), or side by side (``lockstep_episodes``), part of them in
a helper process (``helper.py``); every way gives the same numbers."""

from __future__ import annotations

import weakref
from collections.abc import Mapping

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.envs import DoubleToFloat, GymEnv, RewardSum, StepCounter
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.envs import gym_env as gym_env_of
from sacrl.envs.batched import batched_step
from sacrl.envs.snapshot import restore_gym, snapshot_gym
from sacrl.evaluation.info import EpisodeInfo
from sacrl.threads import one_torch_thread

MAX_EPISODE_STEPS = 100_000  # a safety net; episodes end through the env's own time limit
_COPIES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # gym env -> its copies


@torch.no_grad()
def evaluate(env, policy, episodes: int, seed: int, info_keys: Mapping[str, str] | None = None,
             helper=None) -> dict[str, float]:  # fmt: skip
    """Mean, std, min, max return and mean length over ``episodes`` episodes, plus, for each
    of ``info_keys``, the mean per-episode value (``eval/<key>``; for a max-reduced key also
    the best episode's, ``eval/<key>_max``).

    The env is reseeded with ``seed`` each time, so every evaluation point sees the same
    start states (lower variance across points, and exact on resume). An env built by
    ``sacrl.envs.make_env`` with a policy of one module on ``observation`` is stepped
    directly (``direct_episode``: the same numbers as TorchRL's rollout, at a fraction of
    its cost), its episodes side by side where the env has a ``step_many`` and the policy
    a ``deterministic_rows`` that gives its one-row numbers (``lockstep_episodes``); any
    other pair goes through ``env.rollout``.

    The policy runs on one torch thread (``one_torch_thread``), so the numbers do not
    depend on the run's ``runtime.threads`` (the helper process runs on one too). At two
    threads MKL rounded a batch of rows and each row
    alone differently (TD3's 400-300 actor on an Intel Xeon: 1e-8 apart), so the episodes
    declined to run side by side and took 0.46 ms a step on Ant instead of 0.29.

    ``helper``: a second process that steps part of the side-by-side episodes meanwhile
    (``helper.EpisodeHelper``; the same numbers, as each row is computed
    alone); None, or a helper that is not ready, leaves every episode to this process.
    """
    keys = dict(info_keys or {})
    env.set_seed(seed)
    direct = steps_directly(env, policy)
    returns, lengths = [], []
    info = EpisodeInfo(keys)
    with set_exploration_type(ExplorationType.DETERMINISTIC), one_torch_thread():
        results = lockstep_episodes(env, policy, episodes, list(keys), helper) if direct else None
        if results is None:
            env.set_seed(seed)  # lockstep declined: its resets are undone
            episode = direct_episode if direct else rollout_episode
            results = [episode(env, policy, list(keys)) for _ in range(episodes)]
        for episode_return, length, steps in results:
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
    gym_env, act = gym_env_of(env), policy.module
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
    return float(total), len(dones), _steps(torch.tensor(dones), values)


def lockstep_episodes(env, policy, episodes: int, keys: list[str], helper=None):
    """``direct_episode`` for every episode at once, or None where it cannot give the same
    numbers (the caller then runs them one after another).

    Each episode gets its own copy of the gymnasium env (kept for the next evaluation),
    started in the state the sequential evaluation starts it in: the env reset once per
    episode, each reset's state (``snapshot_gym``: MuJoCo data, disabled legs, the stairs'
    counters) copied into that episode's env. Then per step one ``deterministic_rows``
    forward over the live episodes and one ``step_many`` call (``step_side_by_side``). The
    evaluation's forward computes every row alone (``policies.rows_of``), so a row's action
    does not depend on how many rows share the call, where the host's batched kernel does
    not; that is checked on the start observations at every row count the episodes can come
    down to, and it declines if not. Since no episode's numbers depend on the others', a
    ready ``helper`` takes the last ``episodes // 2`` of them (their start states and the
    actions checked here) and steps them in its process while this one steps the rest; where
    it gives none back, this process steps them too."""
    gym_env, act = gym_env_of(env), policy.module
    step_many = batched_step(type(gym_env.unwrapped))
    if episodes < 2 or step_many is None or not hasattr(act, "deterministic_rows"):
        return None
    copies = _copies(gym_env, episodes)
    starts, snapshots = [], []
    for copy in copies:
        starts.append(gym_env.reset()[0])
        snapshots.append(snapshot_gym(gym_env))
        restore_gym(copy, snapshots[-1])
    obs = torch.as_tensor(np.stack(starts)).to(torch.float32)
    alone = torch.stack([act(row) for row in obs])
    if not rows_alone(act, obs, alone):
        return None
    limit, mine = time_limit(gym_env), episodes - episodes // 2
    if helper is not None and helper.ready():
        helper.start(gym_env.spec, act, snapshots[mine:], obs[mine:], alone[mine:], keys)
    results = step_side_by_side(copies[:mine], obs[:mine], act, keys, limit)
    rest = helper.receive() if helper is not None else None  # None: nothing was sent
    if rest is None:
        rest = step_side_by_side(copies[mine:], obs[mine:], act, keys, limit)
    return [_episode_result(*episode) for episode in results + rest]


def rows_alone(act, obs: torch.Tensor, alone: torch.Tensor) -> bool:
    """Whether ``act.deterministic_rows`` of the first n rows of ``obs`` is ``alone`` (each
    row's action computed by itself) for every n: the episodes can run side by side."""
    rows = range(1, len(obs) + 1)
    return all(torch.equal(act.deterministic_rows(obs[:n]), alone[:n]) for n in rows)


def step_side_by_side(copies: list, obs: torch.Tensor, act, keys: list[str], limit: int):
    """The episodes of ``copies`` (gymnasium envs in their start states, observations
    ``obs``) to their ends, one ``deterministic_rows`` forward over the live episodes and
    one ``step_many`` call a step: each episode's (float32 return, length, info values)."""
    if not copies:
        return []
    n, step_many = len(copies), batched_step(type(copies[0].unwrapped))
    inner, obs = [c.unwrapped for c in copies], obs.clone()
    totals = np.zeros(n, np.float32)
    length = np.zeros(n, np.int64)
    values = {k: [[] for _ in range(n)] for k in keys}
    live = np.arange(n)
    while live.size:
        actions = act.deterministic_rows(obs[live]).numpy()
        new_obs, reward, terminated, step_info = step_many([inner[i] for i in live], actions)
        totals[live] = totals[live] + np.asarray(reward).astype(np.float32)
        length[live] += 1
        for key in keys:
            got = np.asarray(step_info.get(key, np.zeros(live.size)), dtype=np.float32)
            for j, i in enumerate(live):
                values[key][i].append(got[j])
        obs[live] = torch.as_tensor(new_obs).to(torch.float32)
        live = live[~(np.asarray(terminated) | (length[live] >= limit))]
    return [(totals[i], int(length[i]), {k: v[i] for k, v in values.items()}) for i in range(n)]


def _episode_result(total, length: int, values: dict):
    dones = torch.zeros(int(length), dtype=torch.bool)
    dones[-1] = True
    return float(total), int(length), _steps(dones, values)


def _steps(dones: torch.Tensor, values: dict) -> TensorDictBase:
    """An episode's per-step record: its done flags and each info key's float32 values."""
    nxt = {key: torch.tensor(np.array(v, dtype=np.float32)) for key, v in values.items()}
    return TensorDict({"next": {"done": dones, **nxt}}, [len(dones)])


def copy_bytes(env) -> int:
    """What ``lockstep_episodes`` keeps per episode (an env copy and its start snapshot): the
    MuJoCo model's and data's buffers, a lower bound; 0 where it keeps none."""
    inner = gym_env_of(env).unwrapped
    if batched_step(type(inner)) is None or not hasattr(inner, "model"):
        return 0
    return int(inner.model.nbuffer) + 2 * int(inner.data.nbuffer)


def _copies(gym_env, n: int) -> list:
    """``n`` copies of ``gym_env`` made from its spec (its id, arguments and time limit),
    kept with it for its next evaluations."""
    copies = _COPIES.setdefault(gym_env, [])
    while len(copies) < n:
        copies.append(gym.make(gym_env.spec))
    return copies[:n]


def time_limit(gym_env) -> int:
    """The episode limit of ``gym_env``'s ``TimeLimit`` wrapper (or the safety net)."""
    while isinstance(gym_env, gym.Wrapper):
        if isinstance(gym_env, gym.wrappers.TimeLimit):
            return int(gym_env._max_episode_steps)
        gym_env = gym_env.env
    return MAX_EPISODE_STEPS
