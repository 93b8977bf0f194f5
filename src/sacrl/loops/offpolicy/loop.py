"""The one off-policy loop shared by sac, sac_v and td3, for K >= 1 seeds in one process.

collector -> replay buffer -> update -> hooks by frame count (log, evaluate, checkpoint) and
env switches (``schedules.py``: due at a frame or episode count, with an evaluation right
before and right after). Each seed is a ``Lane`` with its own envs, collector, buffer,
evaluation, run folder and RNG stream; only the gradient step is shared: one update of the
algorithm that trains all K seeds (``algos/base.py``; a lone run is K = 1).
Everything a lane owns is in its ``state_dict``, so a run resumes exactly where it stopped.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch

from sacrl import checkpoint as ckpt
from sacrl import envs
from sacrl import status as run_status
from sacrl.evaluation import EpisodeInfo
from sacrl.loops.common import Counters, check_finite, crossed, save_checkpoint
from sacrl.loops.offpolicy.collect import carrier_of, load_carrier
from sacrl.loops.offpolicy.seeds import NO_STREAM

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
class Schedule:
    """Loop settings, by frame count."""

    total_frames: int
    init_random_frames: int
    frames_per_batch: int
    utd_ratio: float
    batch_size: int
    log_every: int
    eval_every: int
    ckpt_every: int
    info_keys: dict[str, str] = field(default_factory=dict)  # env info -> episode reduction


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


class Lane:
    """One seed of the loop: collect and store, its updates' bookkeeping, its hooks."""

    def __init__(self, schedule, algo, collector, buffer, train_env, evaluator, sink, run_dir,
                 switches=(), stream=NO_STREAM):  # fmt: skip
        self.s, self.algo, self.collector, self.buffer = schedule, algo, collector, buffer
        self.train_env, self.evaluator, self.sink = train_env, evaluator, sink
        self.run_dir, self.ckpt_dir = Path(run_dir), Path(run_dir) / "ckpt"
        self.switches = list(switches)  # EnvSwitch hooks (schedules.py)
        self.stream = stream  # this seed's RNG, swapped in around its work
        self.counters = Counters()
        self.update_credit = 0.0  # fractional updates owed (utd_ratio * frames)
        self.acc = Accumulator()
        self.info = EpisodeInfo(schedule.info_keys)  # train/<key>: per-episode env infos

    def store(self, batch) -> None:
        flat = batch.reshape(-1)
        self.buffer.extend(flat.select(*STORED_KEYS))
        self.acc.add_episodes(flat)
        self.info.add(batch)
        self.counters.frames += flat.numel()
        self.counters.episodes += int(flat["next", "done"].sum())

    def updates_due(self) -> int:
        """How many gradient updates the frames collected so far have earned now."""
        if self.counters.frames < max(self.s.init_random_frames, self.s.batch_size):
            return 0
        self.update_credit += self.s.utd_ratio * self.s.frames_per_batch
        n = int(self.update_credit)
        self.update_credit -= n
        return n

    def sample(self, n: int) -> tuple:
        """``n`` training batches: one draw of n batches, one gather instead of n."""
        if n == 0:
            return ()
        return self.buffer.sample(n * self.s.batch_size).split(self.s.batch_size)

    def hooks(self, before: int) -> None:
        after = self.counters.frames
        due = [sw for sw in self.switches if sw.due(after, self.counters.episodes)]
        log = crossed(self.s.log_every, before, after)
        at_budget = log and after >= self.s.total_frames and self.s.eval_every > 0
        do_eval = crossed(self.s.eval_every, before, after) or bool(due) or at_budget
        shown = None  # the last evaluation's return, for the progress bar
        if do_eval or log:
            shown = self.log_row(do_eval)  # with a switch due: the evaluation right before it
        if due and self.sink.keep_every:  # a branch point: the state right before the switch
            self.save(f"{ckpt.SWITCH_PREFIX}{after:09d}.pt")  # (branch=<run>@switch)
        for switch in due:
            switch.apply()
            shown = self.log_row(evaluate=True)  # right after it, at the same frame count
        self.sink.progress(after - before, shown)
        if crossed(self.s.ckpt_every, before, after):
            self.save(ckpt.LAST)

    def log_row(self, evaluate: bool, train: bool = True) -> float | None:
        """One row of metrics: counters, training means since the last row (unless
        ``train`` is off: they stay for the next row), switch columns (e.g.
        ``working_legs``) and, with ``evaluate``, the evaluation. A non-finite loss is
        written as nan, then the run stops. Returns the evaluation's mean return, if any."""
        means = {**self.acc.flush(), **self.info.flush("train")} if train else {}
        row = {**asdict(self.counters), **means}
        for switch in self.switches:
            row.update(switch.columns())
        if evaluate:
            row.update(self.evaluator(self.algo, self.counters))
        self.sink.row(row)
        check_finite(means, self.counters.frames)
        return row.get("eval/return_mean")

    def final_eval(self) -> None:
        """At the budget: the final policy's evaluation, unless it was just evaluated; the
        training means stay for the next row, should the run go on."""
        if self.s.eval_every > 0 and self.evaluator.last_frames != self.counters.frames:
            self.log_row(evaluate=True, train=False)

    def state_dict(self) -> dict:
        acc = self.acc
        return {
            "algo": self.algo.state_dict(),
            "counters": {**asdict(self.counters), "update_credit": self.update_credit},
            "acc": {"sums": acc.sums, "n_updates": acc.n_updates, "returns": acc.returns},
            "best_return": self.evaluator.best_return,
            "buffer": ckpt.buffer_state(self.buffer),
            "env": envs.capture(self.train_env),
            "carrier": carrier_of(self.collector),  # the collector's current step
            "switches": [sw.state_dict() for sw in self.switches],
            "info": self.info.state_dict(),
            "rng": ckpt.rng_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.algo.load_state_dict(state["algo"])
        self.counters = Counters.restore(state["counters"])
        self.update_credit = state["counters"].get("update_credit", 0.0)
        self.acc = Accumulator(**state["acc"])
        self.evaluator.best_return = state["best_return"]
        ckpt.load_buffer_state(self.buffer, state["buffer"])
        restored = envs.restore(self.train_env, state["env"])
        if restored:  # else (worker processes) the collector starts new episodes
            load_carrier(self.collector, state["carrier"])
        for switch, switch_state in zip(self.switches, state.get("switches", []), strict=False):
            switch.load_state_dict(switch_state)  # after the env: both envs get the switch
        if "info" in state:
            self.info.load_state_dict(state["info"], open_episodes=restored)
        ckpt.set_rng_state(state["rng"])

    def save(self, name: str) -> None:
        save_checkpoint(self.state_dict(), self.sink, self.ckpt_dir / name, self.counters.frames)


class OffPolicyLoop:
    """K lanes in lockstep: each collects its batch and stores it, then all take their
    updates (one update of ``group``, the algorithm of all K seeds), then each runs its own
    hooks (logs, evaluation, checkpoints)."""

    def __init__(self, lanes: list[Lane], group):
        self.lanes, self.group = lanes, group
        self.stop_requested = lambda: False

    @property
    def counters(self) -> Counters:
        return self.lanes[0].counters

    @property
    def sink(self):
        return self.lanes[0].sink

    def run(self) -> str:
        """Train until the budget is spent ("done") or a stop is requested ("interrupted")."""
        total = self.lanes[0].s.total_frames
        if self.counters.frames >= total:
            return "done"
        start = time.perf_counter() - self.counters.wall_s
        sources = [iter(lane.collector) for lane in self.lanes]
        while True:
            before = [lane.counters.frames for lane in self.lanes]
            for lane, source in zip(self.lanes, sources, strict=True):
                with lane.stream.active():
                    lane.store(next(source))
            self.learn()
            wall = time.perf_counter() - start
            for lane, frames in zip(self.lanes, before, strict=True):
                lane.counters.wall_s = wall
                with lane.stream.active():
                    lane.hooks(frames)
            if self.counters.frames >= total:
                return self.finish("done")
            if self.stop_requested():
                return self.finish("interrupted")

    def learn(self) -> None:
        """The updates the frames have earned: each seed's batches and noise drawn in its
        own RNG stream, then one update of all seeds per step."""
        due = {lane.updates_due() for lane in self.lanes}
        if len(due) != 1:
            raise RuntimeError(f"the seeds of a group fell out of step: updates due {due}")
        n = due.pop()
        if n == 0:
            return
        batches, noise = [], []
        for lane in self.lanes:
            with lane.stream.active():
                batches.append(lane.sample(n))
                noise.append(self.group.draw_noise(n, lane.s.batch_size))
        for i in range(n):
            step_noise = [None if z is None else z[i] for z in noise]
            out = self.group.update([b[i] for b in batches], step_noise)  # on its device
            for lane, values in zip(self.lanes, out.unbind(0), strict=True):
                lane.acc.add_update(values)
        for lane in self.lanes:
            lane.counters.updates += n

    def finish(self, status: str) -> str:
        """The last checkpoint of every lane; with K > 1 each seed's folder's status too
        (the job's own folder gets its status from the job)."""
        for lane in self.lanes:
            with lane.stream.active():
                if status == "done":
                    lane.final_eval()
                lane.save(ckpt.LAST)
            if len(self.lanes) > 1:
                frames, total = lane.counters.frames, lane.s.total_frames
                rows = lane.sink.metrics.rows
                run_status.write(lane.run_dir, status, frames=frames, total_frames=total, rows=rows)
        return status
