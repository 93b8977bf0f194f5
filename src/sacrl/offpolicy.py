"""The one off-policy loop shared by sac, sac_v and td3.

collector -> replay buffer -> ``algo.update`` (loss, optimiser, targets) -> hooks by frame
count (log, evaluate, checkpoint) and env switches (``schedules.py``: due at a frame or
episode count, with an evaluation right before and right after). Everything the loop owns is
in ``state_dict`` so a run resumes exactly where it stopped.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch

from sacrl import checkpoint as ckpt
from sacrl import envs
from sacrl.evaluate import EpisodeInfo, evaluate_point

# What the algorithms read from a transition; the rest of the collector's output stays out
# of the replay buffer (smaller storage, cheaper sampling).
STORED_KEYS = (
    "observation",
    "action",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "terminated"),
    ("next", "truncated"),
    ("next", "done"),
)


@dataclass
class Counters:
    frames: int = 0
    episodes: int = 0
    updates: int = 0
    wall_s: float = 0.0
    update_credit: float = 0.0  # fractional updates owed (utd_ratio * frames)


@dataclass
class Schedule:
    """Loop settings, by frame count."""

    total_frames: int
    init_random_frames: int
    frames_per_batch: int
    utd_ratio: float
    batch_size: int
    log_every: int
    eval_every: int
    eval_episodes: int
    eval_seed: int
    ckpt_every: int
    info_keys: dict[str, str] = field(default_factory=dict)  # env info -> episode reduction


def crossed(period: int, before: int, after: int) -> bool:
    """True when the count went past a multiple of ``period`` (0 = never)."""
    return period > 0 and after // period > before // period


@dataclass
class Accumulator:
    """Sums of update outputs and finished-episode returns since the last log point."""

    sums: dict = field(default_factory=dict)
    n_updates: int = 0
    returns: list = field(default_factory=list)

    def add_update(self, out) -> None:
        for key, value in out.items():
            self.sums[key] = self.sums.get(key, 0.0) + value
        self.n_updates += 1

    def add_episodes(self, batch) -> None:
        done = batch["next", "done"].squeeze(-1)
        self.returns.append(batch["next", "episode_reward"].squeeze(-1)[done])

    def flush(self) -> dict[str, float]:
        row = {f"train/{k}": (v / self.n_updates).item() for k, v in self.sums.items()}
        finished = torch.cat(self.returns) if self.returns else torch.empty(0)
        if finished.numel():
            row["train/episode_return"] = finished.double().mean().item()
        self.sums, self.n_updates, self.returns = {}, 0, []
        return row


class OffPolicyLoop:
    def __init__(
        self, schedule, algo, collector, buffer, train_env, eval_env, sink, ckpt_dir, switches=()
    ):
        self.s = schedule
        self.algo = algo
        self.collector = collector
        self.buffer = buffer
        self.train_env = train_env
        self.eval_env = eval_env
        self.sink = sink  # .row(dict) writes a log point; .progress(frames, eval)
        self.ckpt_dir = Path(ckpt_dir)
        self.counters = Counters()
        self.acc = Accumulator()
        self.info = EpisodeInfo(schedule.info_keys)  # train/<key>: per-episode env infos
        self.switches = list(switches)  # EnvSwitch hooks (schedules.py)
        self.best_return = -float("inf")
        self.stop_requested = lambda: False

    # -- one iteration, in named steps -------------------------------------------------
    def run(self) -> str:
        """Train until the budget is spent ("done") or a stop is requested ("interrupted")."""
        if self.counters.frames >= self.s.total_frames:
            return "done"
        start = time.perf_counter() - self.counters.wall_s
        for batch in self.collector:
            before = self.counters.frames
            self._store(batch)
            self._learn()
            self.counters.wall_s = time.perf_counter() - start
            self._hooks(before)
            if self.counters.frames >= self.s.total_frames:
                self.save(ckpt.LAST)
                return "done"
            if self.stop_requested():
                self.save(ckpt.LAST)
                return "interrupted"
        return "done"

    def _store(self, batch) -> None:
        flat = batch.reshape(-1)
        self.buffer.extend(flat.select(*STORED_KEYS))
        self.acc.add_episodes(flat)
        self.info.add(batch)
        self.counters.frames += flat.numel()
        self.counters.episodes += int(flat["next", "done"].sum())

    def _learn(self) -> None:
        n = self.updates_due()
        for batch in self.sample(n):
            self.acc.add_update(self.algo.update(batch))
        self.counters.updates += n

    def updates_due(self) -> int:
        """How many gradient updates the frames collected so far have earned now."""
        ready = max(self.s.init_random_frames, self.s.batch_size)
        if self.counters.frames < ready:
            return 0
        self.counters.update_credit += self.s.utd_ratio * self.s.frames_per_batch
        n = int(self.counters.update_credit)
        self.counters.update_credit -= n
        return n

    def sample(self, n: int) -> tuple:
        """``n`` training batches. One draw of n batches: one gather instead of n (same
        distribution, fewer calls)."""
        if n == 0:
            return ()
        return self.buffer.sample(n * self.s.batch_size).split(self.s.batch_size)

    def _hooks(self, before: int) -> None:
        after = self.counters.frames
        due = [sw for sw in self.switches if sw.due(after, self.counters.episodes)]
        do_eval = crossed(self.s.eval_every, before, after) or bool(due)
        row = None
        if do_eval or crossed(self.s.log_every, before, after):
            row = self._log_row(do_eval)  # with a switch due: the evaluation right before it
        for switch in due:
            switch.apply()
            row = self._log_row(evaluate=True)  # right after it, at the same frame count
        self.sink.progress(after - before, row.get("eval/return_mean") if row else None)
        if crossed(self.s.ckpt_every, before, after):
            self.save(ckpt.LAST)

    def _log_row(self, evaluate: bool) -> dict:
        """One row of metrics: counters, training means since the last row, switch columns
        (e.g. ``working_legs``) and, with ``evaluate``, the evaluation."""
        row = {**asdict(self.counters), **self.acc.flush(), **self.info.flush("train")}
        row.pop("update_credit")
        for switch in self.switches:
            row.update(switch.columns())
        if evaluate:
            row.update(self.evaluate())
        self.sink.row(row)
        return row

    def evaluate(self) -> dict[str, float]:
        return evaluate_point(self)

    # -- checkpoint ---------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "algo": self.algo.state_dict(),
            "counters": asdict(self.counters),
            "acc": {
                "sums": self.acc.sums,
                "n_updates": self.acc.n_updates,
                "returns": self.acc.returns,
            },
            "best_return": self.best_return,
            "buffer": ckpt.buffer_state(self.buffer),
            "env": envs.capture(self.train_env),
            "carrier": self.collector._carrier.clone(),  # the collector's current step
            "switches": [sw.state_dict() for sw in self.switches],
            "info": self.info.state_dict(),
            "rng": ckpt.rng_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.algo.load_state_dict(state["algo"])
        self.counters = Counters(**state["counters"])
        self.acc = Accumulator(**state["acc"])
        self.best_return = state["best_return"]
        ckpt.load_buffer_state(self.buffer, state["buffer"])
        restored = envs.restore(self.train_env, state["env"])
        if restored:  # else (worker processes) the collector starts new episodes
            self.collector._carrier.update(state["carrier"])
        for switch, switch_state in zip(self.switches, state.get("switches", []), strict=False):
            switch.load_state_dict(switch_state)  # after the env: both envs get the switch
        if "info" in state:
            self.info.load_state_dict(state["info"], open_episodes=restored)
        ckpt.set_rng_state(state["rng"])

    def save(self, name: str) -> None:
        ckpt.save_atomic(self.state_dict(), self.ckpt_dir / name)
