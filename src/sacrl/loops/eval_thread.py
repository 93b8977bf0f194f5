"""Evaluation in a thread of the run's process, beside training (``eval_overlap=thread``).

The thread owns the evaluation env and runs ``common.Evaluator`` there, one task at a time in
the order the loop sent them (evaluations, env calls such as a leg switch, a resume's best
return): a one-worker ``ThreadPoolExecutor`` keeps that order. At a log point the loop hands
over a copy of the policy as it is at that frame count (and of the algorithm's state, for
``best.pt``) and goes on training, as with the evaluation process (``eval_process``); the
rows wait for their statistics in frame order. The numbers are the in-process evaluation's.

Unlike a child process it needs no second interpreter, no pickling and no spawn: MuJoCo's
step and torch's kernels release the GIL, so the evaluation's physics runs while the update
computes. The evaluation sets its policies deterministic for its own thread only
(``thread_local``), so the collector, acting in the loop's thread, keeps sampling.
"""

from __future__ import annotations

import copy
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.envs import call_unwrapped
from sacrl.loops.common import Counters, Evaluator
from sacrl.loops.eval_process import EvalSpec, Overlapped, VideoRecorder, build_evaluator


class EvalThread(Overlapped):
    """The evaluation answered by one worker thread."""

    def __init__(self, spec: EvalSpec, sink):
        super().__init__(sink)
        self.videos = VideoRecorder(spec)
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sacrl-eval")
        # The env is built in the thread while the loop builds the rest.
        self._evaluator = self.pool.submit(_build_in_thread, spec, self.videos)

    def pass_best(self, value: float) -> None:
        self._submit(_set_best, value)

    def start(self, algo, counters: Counters) -> Pending:
        policy = copy.deepcopy(algo.policy)  # training goes on changing its own
        state = copy.deepcopy(algo.state_dict())
        future = self._submit(_evaluate, self.videos, policy, replace(counters), state)
        self.last_frames = counters.frames
        return Pending(self, future, counters.frames)

    def call(self, method: str, *args) -> None:
        self._submit(_call, method, args)

    def _submit(self, task, *args) -> Future:
        return self.pool.submit(lambda: task(self._evaluator.result(), *args))

    def take(self, answer: tuple, frames: int) -> dict[str, float]:
        """An evaluation's answer taken in the loop's thread: its statistics; the best return
        and the video (published from here) as the process's ``receive`` takes them."""
        stats, best, video = answer
        self._best = best
        if video is not None:
            self.sink.publish_video(Path(video), frames)
        return stats

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)
        if self._evaluator.done() and self._evaluator.exception() is None:
            self._evaluator.result().close()


@dataclass
class Pending:
    """An evaluation handed to the thread: ``result()`` waits for its statistics."""

    thread: EvalThread
    future: Future
    frames: int
    stats: dict[str, float] | None = None

    def done(self) -> bool:
        return self.stats is not None or self.future.done()

    def result(self) -> dict[str, float]:
        if self.stats is None:  # future.result() re-raises the thread's exception
            self.stats = self.thread.take(self.future.result(), self.frames)
        return self.stats


def _build_in_thread(spec: EvalSpec, videos: VideoRecorder) -> Evaluator:
    """The thread's evaluator, its torch ops on one OpenMP thread. ``torch.set_num_threads``
    called here sets this thread's own count (OpenMP keeps one per thread), and the loop's
    stays as it was. Left at the loop's count, the thread's first op started a second team
    of OpenMP workers, and from then on the loop's own update ran 2.7x slower (Reacher SAC,
    2 threads, Intel Xeon: 137-146 updates/s before one evaluation in the thread, 52-55
    after; with this, 131-162 before and after)."""
    torch.set_num_threads(1)
    return build_evaluator(spec, videos)


def _evaluate(evaluator: Evaluator, videos: VideoRecorder, policy, counters, state) -> Any:
    with set_exploration_type(ExplorationType.DETERMINISTIC, thread_local=True):
        stats = evaluator.run(policy, counters, lambda: state)
    return stats, evaluator.best_return, videos.recorded


def _call(evaluator: Evaluator, method: str, args: tuple) -> None:
    call_unwrapped(evaluator.env, method, *args)


def _set_best(evaluator: Evaluator, value: float) -> None:
    evaluator.best_return = value
