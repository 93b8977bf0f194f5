"""A second process for the evaluation's episodes (``eval_split``): the in-loop evaluation
on both cores.

While the loop evaluates, training waits, and the side-by-side episodes
(``sacrl.evaluation.lockstep_episodes``) keep one core busy. With a helper, the loop hands
the last half of them (their start states, the policy's weights and the actions it checked
on their start observations) to a child process, steps the first half itself, and takes the
child's episodes back in their place. Each episode's numbers are computed by itself (every
action row alone, the physics per env), so the statistics are those of one process stepping
all of them, bit for bit; the child checks its first actions against the loop's before it
steps, and gives back None where they differ. Where the child is not ready yet (it imports
torch and MuJoCo when the run starts), is gone, or fails, the loop steps those episodes
itself: nothing is lost and the numbers do not change, only the time.

Measured on a 2-core Intel Xeon: an Ant evaluation (10 episodes of 1,000 steps) 1.76-1.84x
faster (TD3: 2.98 s in one process, 1.75 s in two), a Reacher one (10 x 50 steps, 0.05 s)
about as fast (``bench/results/eval_split_xeon.md``); so ``eval_split=auto`` leaves
evaluations under 2,000 steps to the loop (``offpolicy/build.py``'s ``eval_helper``).
"""

from __future__ import annotations

import io
import os
import signal
import socket
import subprocess
import sys
import traceback
import warnings
from multiprocessing.connection import Connection
from pathlib import Path

import gymnasium as gym
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from sacrl.envs.snapshot import restore_gym
from sacrl.evaluation import rows_alone, step_side_by_side, time_limit
from sacrl.loops.common import die_with_parent


class EpisodeHelper:
    """The loop's end of the child: ``ready()``, ``start(...)`` a share of an evaluation's
    episodes, ``receive()`` them, ``close()``. One evaluation at a time.

    The child is ``python -m sacrl.loops.eval_split``, not a multiprocessing child: those
    import the script that started the run again (``spawn``), and a script without an
    ``if __name__ == "__main__":`` guard would start a second run there. It runs in a
    session of its own, so a Ctrl-C to the terminal reaches the run alone (which closes it),
    and dies with the run however the run dies."""

    def __init__(self):
        mine, theirs = socket.socketpair()
        src = str(Path(__file__).resolve().parents[2])  # sacrl's folder: importable there
        path = os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH")) if p)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sacrl.loops.eval_split", str(theirs.fileno()),
             str(os.getpid())],
            pass_fds=[theirs.fileno()], stdin=subprocess.DEVNULL, start_new_session=True,
            env={**os.environ, "PYTHONPATH": path},
        )  # fmt: skip
        theirs.close()
        self.conn = Connection(mine.detach())
        self.up = False  # the child said it is ready
        self.gone = False  # it failed or died: the loop steps every episode
        self.owed = False  # an answer is on its way that no one has taken yet

    def ready(self) -> bool:
        """Whether the child can take episodes now (it never waits for the child's start)."""
        if self.up or self.gone:
            return self.up and not self.gone
        try:
            if self.conn.poll(0):
                self.up = self.conn.recv() == "ready"
        except (EOFError, OSError):
            self._drop("it died while starting")
        return self.up and not self.gone

    def start(self, spec, act, snapshots, obs, alone, keys) -> None:
        """Send episodes: their env's gymnasium spec, the acting module ``act``, each
        episode's start state, start observation and first action as the loop computed it,
        and the info keys. An answer to an earlier share that was never taken (its
        evaluation raised) is taken and dropped first, so each answer meets its share."""
        if self.owed:
            self.receive()
        buf = io.BytesIO()
        torch.save((spec, act, snapshots, obs, alone, keys), buf)
        try:
            self.conn.send_bytes(buf.getbuffer())
            self.owed = True
        except (BrokenPipeError, OSError):
            self._drop("it is gone")

    def receive(self):
        """The child's episodes, or None (none were sent, or it declined, failed or died)."""
        if self.gone or not self.owed:
            return None
        self.owed = False
        try:
            status, value = self.conn.recv()
        except (EOFError, OSError):
            self._drop("it died during an evaluation")
            return None
        if status == "error":
            self._drop(f"it failed:\n{value}")
            return None
        return value

    def _drop(self, why: str) -> None:
        if not self.gone:
            warnings.warn(
                f"eval_split: the evaluation's helper process is dropped ({why}); this "
                "process steps every episode from now on (the same numbers)",
                RuntimeWarning,
                stacklevel=3,
            )
        self.gone = True

    def close(self) -> None:
        """End the child: a ready one at its next message, one still importing at once (it
        holds nothing yet, and a short run need not wait for its imports)."""
        if not self.ready():
            self.proc.kill()
        try:
            self.conn.send_bytes(b"")  # the child's end-of-work message
        except (BrokenPipeError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.conn.close()


def serve(conn, parent_pid: int) -> None:
    """The child: answer shares of evaluations until the parent closes the pipe."""
    die_with_parent(parent_pid)  # a kill -9 of the run leaves no helper behind
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    torch.set_num_threads(1)  # the evaluation's forwards run on one thread in the loop too
    copies: list = []
    conn.send("ready")
    try:
        while data := conn.recv_bytes():
            try:
                conn.send(("ok", share(copies, *torch.load(io.BytesIO(data), weights_only=False))))
            except Exception:  # noqa: BLE001 - the loop drops the helper and steps them itself
                conn.send(("error", traceback.format_exc()))
    except EOFError:  # the parent closed its end, or died
        pass
    finally:
        for env in copies:
            env.close()


def share(copies: list, spec, act, snapshots, obs, alone, keys):
    """Step the episodes sent, as ``lockstep_episodes`` steps its own: copies of the env made
    from ``spec`` (kept for the next evaluation), each set to its start state. None where
    this process's actions on the start observations are not the loop's."""
    if copies and copies[0].spec != spec:  # another env than the last evaluation's
        for env in copies:
            env.close()
        copies.clear()
    while len(copies) < len(snapshots):
        copies.append(gym.make(spec))
    mine = copies[: len(snapshots)]
    for env, snapshot in zip(mine, snapshots, strict=True):
        restore_gym(env, snapshot)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        if not (torch.equal(torch.stack([act(row) for row in obs]), alone)
                and rows_alone(act, obs, alone)):  # fmt: skip
            return None
        return step_side_by_side(mine, obs, act, keys, time_limit(mine[0]))


if __name__ == "__main__":  # the helper process: python -m sacrl.loops.eval_split FD PID
    serve(Connection(int(sys.argv[1])), int(sys.argv[2]))
