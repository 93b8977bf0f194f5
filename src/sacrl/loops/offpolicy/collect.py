"""The training env's batches: TorchRL's ``Collector``, or ``DirectCollector`` where the pair
allows it (one ``make_env`` env in this process and a native acting module).

``DirectCollector`` steps the gymnasium env under the TorchRL one itself, the way
``evaluation.episodes.direct_episode`` does for the evaluation: the same random warm-up draws, the
same float32 observations and rewards, the same return sums and resets, so every batch
holds the numbers TorchRL's would (tested key by key), without TorchRL's per-step
tensordicts, transforms and ``step_mdp`` (about 0.35 ms a frame, a twentieth of an Ant
frame's update). Both keep the collector's current step (the carrier) in one format, so
a checkpoint of either resumes with either.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.collectors import Collector
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.envs import ScalarInfoReader, gym_env
from sacrl.evaluation.episodes import steps_directly

CARRIER_KEYS = ("observation", "episode_reward", "step_count")  # a step's running state


def make_collector(cfg, train_env, policy, device, frames_done: int):
    """The lane's collector; ``frames_done`` frames of the random warm-up are already
    collected (a resume)."""
    random_frames = max(0, cfg.offpolicy.init_random_frames - frames_done)
    if collects_directly(train_env, policy):
        return DirectCollector(train_env, policy, cfg.offpolicy.frames_per_batch,
                               random_frames, device)  # fmt: skip
    return torchrl_collector(train_env, policy, cfg.offpolicy.frames_per_batch,
                             random_frames, device)  # fmt: skip


def torchrl_collector(env, policy, frames_per_batch: int, init_random_frames: int, device):
    """TorchRL's ``Collector`` as the loop runs it (and as DirectCollector reproduces it)."""
    return Collector(
        env,
        policy,
        frames_per_batch=frames_per_batch,
        total_frames=-1,
        init_random_frames=init_random_frames,
        exploration_type=ExplorationType.RANDOM,
        device=device,
        storing_device="cpu",
        auto_register_policy_transforms=False,  # our policies need no env transform
        track_traj_ids=False,  # unused, and about 0.4 ms a frame
    )


def collects_directly(env, policy) -> bool:
    """Whether ``DirectCollector`` gives this pair's batches: the evaluation's condition
    (``steps_directly``), with step infos read by ``ScalarInfoReader`` only; never a
    ``ParallelEnv`` (its workers own their envs)."""
    if not isinstance(env, TransformedEnv) or not steps_directly(env, policy):
        return False
    return all(isinstance(r, ScalarInfoReader) for r in env.base_env.info_dict_reader)


def carrier_of(collector) -> TensorDictBase:
    """The collector's current step (observation, running return and length), for a
    checkpoint."""
    if isinstance(collector, DirectCollector):
        return collector.carrier()
    return collector._carrier.clone()


def load_carrier(collector, carrier: TensorDictBase) -> None:
    """Continue the episode a checkpoint's ``carrier_of`` saved (the env's own state is
    restored separately, ``envs.restore``)."""
    if isinstance(collector, DirectCollector):
        collector.load_carrier(carrier)
    else:
        collector._carrier.update(carrier)


class DirectCollector:
    """TorchRL's ``Collector`` (``frames_per_batch`` frames a batch, random actions from the
    action spec while fewer than ``init_random_frames`` were collected, the policy in
    RANDOM exploration after) for one ``make_env`` env and a plain acting module, stepping
    gymnasium directly. A batch holds what the loop reads: ``observation``, ``action`` and
    ``next``'s observation, reward, terminated, truncated, done, episode_reward,
    step_count and the step infos."""

    def __init__(self, env, policy, frames_per_batch: int, init_random_frames: int, device):
        self.env, self.frames_per_batch = env, int(frames_per_batch)
        self.init_random_frames, self.frames = int(init_random_frames), 0
        self.device = torch.device(device)
        self._gym, self._act = gym_env(env), policy.module
        self._action_spec = env.input_spec["full_action_spec"]
        self._info_keys = [k for r in env.base_env.info_dict_reader for k in r.keys]
        with torch.no_grad():
            self.load_carrier(env.reset())  # TorchRL's Collector starts with a reset too

    def carrier(self) -> TensorDictBase:
        return TensorDict(
            {
                "observation": self._obs.clone(),
                "episode_reward": torch.tensor([self._return], dtype=torch.float32),
                "step_count": torch.tensor([self._length], dtype=torch.int64),
            },
            [],
        )

    def load_carrier(self, carrier: TensorDictBase) -> None:
        self._obs = carrier["observation"].to("cpu", torch.float32).clone()
        self._return = np.float32(carrier["episode_reward"].reshape(()).item())
        self._length = int(carrier["step_count"].reshape(()).item())

    def __iter__(self) -> Iterator[TensorDictBase]:
        while True:
            yield self.next_batch()

    def next_batch(self) -> TensorDictBase:
        random = self.frames < self.init_random_frames  # per batch, as TorchRL's
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM, thread_local=True):
            steps = [self._step(random) for _ in range(self.frames_per_batch)]
        self.frames += self.frames_per_batch
        return self._batch(steps)

    def _action(self, random: bool) -> torch.Tensor:
        if random:
            return self._action_spec.rand(torch.Size([]))["action"]
        return self._act(self._obs.to(self.device)).to("cpu")

    def _step(self, random: bool) -> tuple:
        obs, action = self._obs, self._action(random)
        next_obs, reward, terminated, truncated, info = self._gym.step(action.numpy())
        next_obs = torch.as_tensor(next_obs).to(torch.float32)
        reward = np.float32(reward)
        self._return, self._length = self._return + reward, self._length + 1
        terminated, truncated = bool(terminated), bool(truncated)
        infos = [np.float32(info.get(key, 0.0)) for key in self._info_keys]
        step = (obs, action, next_obs, reward, terminated, truncated, self._return,
                self._length, infos)  # fmt: skip
        if terminated or truncated:  # TorchRL's maybe_reset: a new episode's first step
            first, _ = self._gym.reset()
            next_obs = torch.as_tensor(first).to(torch.float32)
            self._return, self._length = np.float32(0.0), 0
        self._obs = next_obs
        return step

    def _batch(self, steps: list[tuple]) -> TensorDictBase:
        obs, action, next_obs, reward, terminated, truncated, ret, length, infos = zip(
            *steps, strict=True
        )
        terminated, truncated = _column(terminated, torch.bool), _column(truncated, torch.bool)
        nxt = {
            "observation": torch.stack(next_obs),
            "reward": _column(reward, torch.float32),
            "terminated": terminated,
            "truncated": truncated,
            "done": terminated | truncated,
            "episode_reward": _column(ret, torch.float32),
            "step_count": _column(length, torch.int64),
        }
        values = np.array(infos, dtype=np.float32).reshape(len(steps), len(self._info_keys))
        for i, key in enumerate(self._info_keys):
            nxt[key] = torch.from_numpy(values[:, i].copy())
        batch = {"observation": torch.stack(obs), "action": torch.stack(action), "next": nxt}
        return TensorDict(batch, [len(steps)])

    def shutdown(self) -> None:
        """As TorchRL's ``Collector.shutdown``: the env is closed."""
        if not self.env.is_closed:
            self.env.close()


def _column(values, dtype) -> torch.Tensor:
    """Per-step scalars as a [T, 1] column, as TorchRL's batches hold them."""
    return torch.tensor(np.array(values), dtype=dtype).unsqueeze(-1)
