"""The per-episode reduction of env infos (``env.info_keys``), shared by the evaluation rows
(``eval/<key>``) and the training rows (``train/<key>``)."""

from __future__ import annotations

from collections.abc import Mapping

import torch
from tensordict import TensorDictBase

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
