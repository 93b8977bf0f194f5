"""Evaluation in a child process, beside training (``eval_overlap=true``).

The child owns the evaluation env (built from the same config and seed as the in-process
one), ``best.pt`` and the videos, and runs ``common.Evaluator`` there. At a log point the loop
sends a copy of the policy as it is at that frame count (and the algorithm's state, for
``best.pt``) and goes on training; the statistics come back later and the loop writes the
row then, rows kept in frame order. So every number is what the in-process evaluation gives
(the same weights, env, seed and code), only the time a row is written moves.

Messages go one way in order (evaluate, call an env method such as a leg switch, set the
best return) and each gets one answer, in order; an evaluation's answer is its statistics.
A failure in the child comes back as its traceback and is raised in the loop.
"""

from __future__ import annotations

import io
import multiprocessing as mp
import os
import signal
import threading
import traceback
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch

from sacrl.envs import call_unwrapped, make_env
from sacrl.loops.common import Counters, Evaluator, die_with_parent
from sacrl.rundir import record_eval_video


class EvalProcessError(RuntimeError):
    """The evaluation process failed (its traceback is the message) or died."""


@dataclass(frozen=True)
class EvalSpec:
    """What the child needs to build its evaluation: the env config (every leg working, as the
    loop builds it) and seed, the episodes, info keys, checkpoint folder and videos."""

    env_cfg: dict
    seed: int
    episodes: int
    info_keys: dict
    ckpt_dir: str
    render_size: tuple[int, int] | None = None
    video_dir: str | None = None  # None = no videos
    video_seed: int = 0


class Overlapped:
    """What an evaluation beside training shares, wherever it runs: ``common.Evaluator``'s
    interface (``start``, ``best_return``, ``last_frames``, ``env`` for the env switches,
    ``close``); ``best_return`` is the last answer's, or a resume's, which is passed on."""

    def __init__(self, sink):
        self.sink = sink  # the videos recorded away from the loop are published from here
        self._best = -float("inf")
        self.last_frames: int | None = None
        self.env = EnvProxy(self)

    @property
    def best_return(self) -> float:
        return self._best

    @best_return.setter
    def best_return(self, value: float) -> None:  # a resume's, before any evaluation
        self._best = value
        self.pass_best(value)

    def pass_best(self, value: float) -> None:
        raise NotImplementedError

    def call(self, method: str, *args) -> None:
        """``method(*args)`` on the evaluation env, in order with the evaluations."""
        raise NotImplementedError


def build_evaluator(spec: EvalSpec, videos: VideoRecorder) -> Evaluator:
    env = make_env(spec.env_cfg, seed=spec.seed, device="cpu", render_size=spec.render_size)
    return Evaluator(env, spec.episodes, spec.seed, spec.info_keys, spec.ckpt_dir, videos)


class EvalProcess(Overlapped):
    """The evaluation answered by a child process."""

    def __init__(self, spec: EvalSpec, sink):
        super().__init__(sink)
        ctx = mp.get_context("spawn")  # a fresh interpreter: no threads or locks inherited
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=serve, args=(child, spec, os.getpid()), daemon=True)
        with _ctrl_c_ignored():  # inherited: a Ctrl-C while the child imports is the run's
            self.proc.start()
        child.close()
        self.waiting: deque[Pending | None] = deque()  # one per message sent, in order

    def pass_best(self, value: float) -> None:
        self._send(("best", value), None)

    def start(self, algo, counters: Counters) -> Pending:
        pending = Pending(self, counters.frames)
        message = ("eval", algo.policy, algo.state_dict(), asdict(counters))
        self._send(message, pending)
        self.last_frames = counters.frames
        return pending

    def call(self, method: str, *args) -> None:
        self._send(("call", method, args), None)

    def _send(self, message: tuple, pending: Pending | None) -> None:
        buf = io.BytesIO()
        torch.save(message, buf)  # copies the tensors: training goes on changing its own
        try:
            self.conn.send_bytes(buf.getbuffer())
        except (BrokenPipeError, OSError) as err:
            while self.receive(block=False):  # its last answer says why, if it sent one
                pass
            raise EvalProcessError(f"the evaluation process is gone ({self._exit()})") from err
        self.waiting.append(pending)

    def receive(self, block: bool) -> bool:
        """Take the next answer (waiting for it with ``block``); False when none came."""
        try:
            if not self.conn.poll(None if block and self.waiting else 0):
                return False
            status, value = self.conn.recv()
        except (EOFError, OSError) as err:
            raise EvalProcessError(
                f"the evaluation process died ({self._exit()}); a script that starts a run "
                "when it is imported needs `if __name__ == '__main__':` around that (the "
                "process imports the script again), or use eval_overlap=false"
            ) from err
        pending = self.waiting.popleft() if self.waiting else None  # else: its start failed
        if status == "error":
            raise EvalProcessError(f"evaluation failed in its process:\n{value}")
        if pending is not None:
            stats, best, video = value
            self._best = best
            if video is not None:
                self.sink.publish_video(Path(video), pending.frames)
            pending.stats = stats
        return True

    def _exit(self) -> str:
        self.proc.join(timeout=1)
        code = self.proc.exitcode
        return "still running" if code is None else f"exit code {code}"

    def close(self) -> None:
        try:
            self.conn.send_bytes(b"")  # the child's end-of-work message
        except (BrokenPipeError, OSError):
            pass
        self.proc.join(timeout=10)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join()
        self.conn.close()


@contextmanager
def _ctrl_c_ignored() -> Iterator[None]:
    """SIGINT ignored while a child starts: an ignored signal stays ignored in it (exec keeps
    the disposition, and Python then installs no KeyboardInterrupt handler), so a Ctrl-C to
    the process group stops the run as usual (the loop drains and closes the child) instead
    of killing the child in its imports."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@dataclass
class Pending:
    """An evaluation sent to the process: ``result()`` waits for its statistics."""

    process: EvalProcess
    frames: int
    stats: dict[str, float] | None = None

    def done(self) -> bool:
        while self.stats is None and self.process.receive(block=False):
            pass
        return self.stats is not None

    def result(self) -> dict[str, float]:
        while self.stats is None:
            if not self.process.receive(block=True):
                raise EvalProcessError("an evaluation was waited for that was never sent")
        return self.stats


class EnvProxy:
    """Stands for the child's env where the loop's env switches call it: ``call_unwrapped``
    reaches ``proxy.unwrapped.<method>(...)``, which is sent to the child in order."""

    def __init__(self, process: EvalProcess):
        self.unwrapped = _Methods(process)


class _Methods:
    def __init__(self, process: EvalProcess):
        self._process = process

    def __getattr__(self, method: str):
        if method.startswith("_"):
            raise AttributeError(method)
        return lambda *args: self._process.call(method, *args)


class VideoRecorder:
    """The evaluation's sink away from the loop: records a video at each evaluation, for the
    loop to publish when it takes the statistics."""

    def __init__(self, spec: EvalSpec):
        self.spec = spec
        self.recorded: str | None = None

    def eval_video(self, env, policy, frames: int) -> None:
        self.recorded = None
        if self.spec.video_dir is not None:
            path = record_eval_video(self.spec.video_dir, self.spec.video_seed, env, policy, frames)
            self.recorded = str(path)


def serve(conn, spec: EvalSpec, parent_pid: int) -> None:
    """The child: build the env, then answer messages until the parent closes the pipe."""
    die_with_parent(parent_pid)  # a kill -9 of the run leaves no evaluation behind
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the parent drains and closes us
    torch.set_num_threads(1)
    env, videos = None, VideoRecorder(spec)
    try:
        evaluator = build_evaluator(spec, videos)
        env = evaluator.env
        while data := conn.recv_bytes():
            message = torch.load(io.BytesIO(data), weights_only=False)
            try:
                conn.send(("ok", answer(evaluator, videos, message)))
            except Exception:  # noqa: BLE001 - the parent raises it with the traceback
                conn.send(("error", traceback.format_exc()))
    except EOFError:  # the parent closed its end, or died
        pass
    except Exception:  # noqa: BLE001 - building the env failed: the first answer says why
        try:
            conn.send(("error", traceback.format_exc()))
        except (BrokenPipeError, OSError):
            pass
    finally:
        if env is not None:
            env.close()


def answer(evaluator: Evaluator, videos: VideoRecorder, message: tuple) -> Any:
    kind, *args = message
    if kind == "eval":
        policy, algo_state, counters = args
        stats = evaluator.run(policy, Counters(**counters), lambda: algo_state)
        return stats, evaluator.best_return, videos.recorded
    if kind == "call":
        method, call_args = args
        call_unwrapped(evaluator.env, method, *call_args)
        return None
    if kind == "best":
        evaluator.best_return = args[0]
        return None
    raise ValueError(f"unknown message {kind!r}")
