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
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl import checkpoint as ckpt
from sacrl import envs
from sacrl import status as run_status
from sacrl.algos.policies import acting_weights, sync_weights
from sacrl.errors import Diverged
from sacrl.evaluation import EpisodeInfo
from sacrl.loops.common import Counters, check_finite, crossed
from sacrl.loops.offpolicy.collect import carrier_of, load_carrier
from sacrl.loops.offpolicy.seeds import NO_STREAM
from sacrl.threads import one_torch_thread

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
                 switches=(), stream=NO_STREAM, acting=None):  # fmt: skip
        self.s, self.algo, self.collector, self.buffer = schedule, algo, collector, buffer
        # offpolicy.collect_overlap: the collector's own copy of the policy (lagged_copy),
        # set to the trained one right before each round of updates; and a batch collected
        # ahead that a stop left unstored (it is saved, and stored first on resume).
        self.acting, self.pending = acting, None
        self.train_env, self.evaluator, self.sink = train_env, evaluator, sink
        self.run_dir, self.ckpt_dir = Path(run_dir), Path(run_dir) / "ckpt"
        self.switches = list(switches)  # EnvSwitch hooks (schedules.py)
        self.stream = stream  # this seed's RNG, swapped in around its work
        self.counters = Counters()
        self.update_credit = 0.0  # fractional updates owed (utd_ratio * frames)
        self.acc = Accumulator()
        self.info = EpisodeInfo(schedule.info_keys)  # train/<key>: per-episode env infos
        self.rows: deque[tuple[dict, Any]] = deque()  # (row, its pending evaluation or None)

    def store(self, batch) -> None:
        flat = batch.reshape(-1)
        self.buffer.extend(flat.select(*STORED_KEYS))
        self.acc.add_episodes(flat)
        self.info.add(batch)
        self.counters.frames += flat.numel()
        self.counters.episodes += int(flat["next", "done"].sum())

    def sync_acting(self) -> None:
        """The policy the next batch acts with: the trained one as it is now, before the
        updates this batch earns (so a batch acts with weights one batch of updates old)."""
        if self.acting is not None:
            sync_weights(self.acting, self.algo.policy)

    def may_collect_ahead(self, before: int) -> bool:
        """Whether the next batch may be collected while this one's updates and hooks run:
        it acts with the policy (not the global RNG's random warm-up), and the hooks neither
        switch the training env nor checkpoint it."""
        after, episodes = self.counters.frames, self.counters.episodes
        return (
            after >= self.s.init_random_frames
            and not any(sw.due(after, episodes) for sw in self.switches)
            and not crossed(self.s.ckpt_every, before, after)
        )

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
        if do_eval or log:
            self.log_row(do_eval)  # with a switch due: the evaluation right before it
        for switch in due:
            switch.apply()
            self.log_row(evaluate=True)  # right after it, at the same frame count
        shown = self.write_rows(block=False)
        self.sink.progress(after - before, shown)
        if crossed(self.s.ckpt_every, before, after):
            self.save(ckpt.LAST)

    def log_row(self, evaluate: bool, train: bool = True) -> None:
        """One row of metrics: counters, training means since the last row (unless
        ``train`` is off: they stay for the next row), switch columns (e.g.
        ``working_legs``) and, with ``evaluate``, the evaluation. It is written once its
        evaluation is in (``write_rows``): at once in this process, later from an
        evaluation process (``eval_overlap``)."""
        means = {**self.acc.flush(), **self.info.flush("train")} if train else {}
        row = {**asdict(self.counters), **means}
        for switch in self.switches:
            row.update(switch.columns())
        pending = self.evaluator.start(self.algo, self.counters) if evaluate else None
        self.rows.append((row, pending))
        try:
            check_finite(means, self.counters.frames)
        except Diverged:  # a non-finite loss is written as nan, then the run stops
            self.write_rows(block=True)
            raise

    def write_rows(self, block: bool) -> float | None:
        """Write the queued rows, in order, up to the first whose evaluation is still out
        (with ``block``: all of them); the last evaluation return written, if any."""
        shown = None
        while self.rows:
            row, pending = self.rows[0]
            if pending is not None:
                if not (block or pending.done()):
                    break
                row.update(pending.result())
                shown = row["eval/return_mean"]
            self.rows.popleft()
            self.sink.row(row)
        return shown

    def final_eval(self) -> None:
        """At the budget: the final policy's evaluation, unless it was just evaluated; the
        training means stay for the next row, should the run go on."""
        if self.s.eval_every > 0 and self.evaluator.last_frames != self.counters.frames:
            self.log_row(evaluate=True, train=False)
        self.write_rows(block=True)

    def state_dict(self) -> dict:
        """Taken after every queued row is written (``save``): ``best_return`` is then the
        best of every evaluation so far."""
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
            **self.acting_state(),
        }

    def acting_state(self) -> dict:
        if self.acting is None:
            return {}
        weights = [t.clone() for t in acting_weights(self.acting)]
        generator = self.acting.module.generator
        return {"acting": {"weights": weights, "rng": generator.get_state()},
                "pending": self.pending}  # fmt: skip

    def load_acting_state(self, state: dict) -> None:
        if self.acting is None:
            return
        with torch.no_grad():
            for mine, saved in zip(acting_weights(self.acting), state["acting"]["weights"],
                                   strict=True):  # fmt: skip
                mine.copy_(saved)
        self.acting.module.generator.set_state(state["acting"]["rng"])
        self.pending = state["pending"]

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
        self.load_acting_state(state)

    def save(self, name: str) -> None:
        self.write_rows(block=True)  # nothing of what the checkpoint covers is left out
        state = self.state_dict()
        check_finite(state["algo"], self.counters.frames)  # keep the last finite checkpoint
        ckpt.save_atomic(state, self.ckpt_dir / name, keep_previous=name == ckpt.LAST)


def _collect(source):
    """The collector's next batch, in the collecting thread: its exploration mode is that
    thread's own, so an evaluation in the loop's thread stays deterministic meanwhile."""
    with set_exploration_type(ExplorationType.RANDOM, thread_local=True):
        return _lagged_batch(source)


def _lagged_batch(source):
    """The lagged collector's next batch, its forwards on one torch thread wherever it is
    collected (the collecting thread or the loop's), so both give the same numbers. At the
    loop's count, the collecting thread's first op started a second team of OpenMP workers
    beside the update's, and the run went at about half the rate it goes on one thread
    (Reacher SAC, 2 threads, Intel Xeon)."""
    with one_torch_thread():
        return next(source)


class Feed:
    """A lane's batches for the loop: the collector's next batch when the loop asks."""

    def __init__(self, lane: Lane):
        self.source = iter(lane.collector)

    def next(self):
        return next(self.source)

    def stored(self, lane: Lane, before: int, going_on) -> None:
        """The batch is stored; its updates and hooks come next."""

    def settle(self) -> None:
        """The updates and hooks are done."""

    def abandon(self) -> None:
        """The updates or hooks failed."""

    def keep(self, lane: Lane) -> None:
        """The run stops here."""


class LaggedFeed(Feed):
    """``offpolicy.collect_overlap`` (K = 1): each batch acts with the policy as it was
    before the previous batch's updates (``Lane.sync_acting``) and draws its noise from the
    collector's own generator, so the next batch is collected in a thread while this one's
    updates and hooks run, whenever ``may_collect_ahead`` allows; where it does not, it is
    collected when the loop asks, to the same numbers. A stop that finds a batch collected
    ahead leaves it in ``lane.pending`` (the checkpoint keeps it; a resume stores it first)."""

    def __init__(self, lane: Lane, pool: ThreadPoolExecutor):
        super().__init__(lane)
        self.pool, self.future = pool, None
        self.ahead, lane.pending = lane.pending, None

    def next(self):
        batch, self.ahead = self.ahead, None
        return batch if batch is not None else _lagged_batch(self.source)

    def stored(self, lane: Lane, before: int, going_on) -> None:
        lane.sync_acting()
        if lane.may_collect_ahead(before) and going_on():
            self.future = self.pool.submit(_collect, self.source)

    def settle(self) -> None:
        if self.future is not None:
            self.ahead, self.future = self.future.result(), None

    def abandon(self) -> None:
        if self.future is not None:  # let the thread finish first
            self.future.cancel() or self.future.exception()

    def keep(self, lane: Lane) -> None:
        lane.pending = self.ahead  # collected, not stored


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
        if self.counters.frames >= self.lanes[0].s.total_frames:
            return "done"
        with ExitStack() as stack:
            if self.lanes[0].acting is not None:  # collect_overlap: one seed (the schema's rule)
                pool = stack.enter_context(
                    ThreadPoolExecutor(1, thread_name_prefix="sacrl-collect")
                )
                feeds = [LaggedFeed(self.lanes[0], pool)]
            else:
                feeds = [Feed(lane) for lane in self.lanes]
            return self.run_feeds(feeds)

    def run_feeds(self, feeds: list[Feed]) -> str:
        total = self.lanes[0].s.total_frames
        start = time.perf_counter() - self.counters.wall_s
        pairs = list(zip(self.lanes, feeds, strict=True))

        def going_on() -> bool:  # asked only by a feed that may collect ahead
            return self.counters.frames < total and not self.stop_requested()

        while True:
            before = [lane.counters.frames for lane in self.lanes]
            for (lane, feed), frames in zip(pairs, before, strict=True):
                with lane.stream.active():
                    lane.store(feed.next())
                    feed.stored(lane, frames, going_on)
            try:
                self.learn()
                wall = time.perf_counter() - start
                for lane, frames in zip(self.lanes, before, strict=True):
                    lane.counters.wall_s = wall
                    with lane.stream.active():
                        lane.hooks(frames)
            except BaseException:
                for feed in feeds:
                    feed.abandon()
                raise
            for feed in feeds:
                feed.settle()
            if self.counters.frames >= total:
                return self.finish("done")
            if self.stop_requested():
                for lane, feed in pairs:
                    feed.keep(lane)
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
                run_status.write(lane.run_dir, status, frames=frames, total_frames=total)
        return status
