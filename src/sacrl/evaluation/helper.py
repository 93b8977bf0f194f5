"""A second process for the evaluation's episodes (``runtime.eval_helper``): the evaluation
on both cores.

While the loop evaluates, training waits, and the side-by-side episodes
(``episodes.lockstep_episodes``) keep one core busy. With a helper, the loop hands
the last half of them (their start states, the policy's weights and the actions it checked
on their start observations) to a child process, steps the first half itself, and takes the
child's episodes back in their place. Each episode's numbers are computed by itself (every
action row alone, the physics per env), so the statistics are those of one process stepping
all of them, bit for bit; the child checks its first actions against the loop's before it
steps, and gives back None where they differ. Where the child is not ready yet (it imports
torch and MuJoCo when the run starts), is gone, or fails, the loop steps those episodes
itself: nothing is lost and the numbers do not change, only the time.

One helper serves every evaluator of a process (a seed group's too): ``acquire`` starts it
with the first, ``release`` closes it with the last. ``wanted`` is the ``auto`` rule: it
pays where an evaluation is long and steps its episodes side by side
(``bench/results/README.md`` lists the measurement).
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

from sacrl.envs import gym_env
from sacrl.envs.batched import batched_step
from sacrl.envs.snapshot import restore_gym
from sacrl.evaluation.episodes import rows_alone, step_side_by_side, time_limit
from sacrl.signals import die_with_parent

# ``auto`` starts the helper for evaluations of at least this many env steps (10 Ant
# episodes are 10,000; 10 Reacher ones are 500, where it gains nothing and costs its start
# and memory), where the run has two torch threads or more (two cores).
AUTO_STEPS = 2000
_SHARED: dict = {"helper": None, "users": 0}  # the process's helper and its evaluators
CHILD = "from sacrl.evaluation.helper import main; main()"


def wanted(setting: bool | str, env, episodes: int) -> bool:
    """Whether an evaluation of ``episodes`` episodes on ``env`` (a ``make_env`` env) uses
    the helper: ``true`` wherever it has two episodes or more; ``auto`` there too where the
    run has 2+ torch threads, the env steps its episodes side by side and an evaluation is at
    least ``AUTO_STEPS`` steps long."""
    if setting is False or episodes < 2:
        return False
    if setting == "auto":
        inner = gym_env(env)
        return (torch.get_num_threads() >= 2 and batched_step(type(inner.unwrapped)) is not None
                and episodes * time_limit(inner) >= AUTO_STEPS)  # fmt: skip
    return True


def acquire() -> EpisodeHelper:
    """The process's helper, started by its first evaluator."""
    if _SHARED["helper"] is None:
        _SHARED["helper"] = EpisodeHelper()
    _SHARED["users"] += 1
    return _SHARED["helper"]


def release() -> None:
    """An evaluator is done with the helper; the last one closes it."""
    _SHARED["users"] -= 1
    if _SHARED["users"] <= 0 and _SHARED["helper"] is not None:
        _SHARED["helper"].close()
        _SHARED["helper"], _SHARED["users"] = None, 0


class EpisodeHelper:
    """The loop's end of the child: ``ready()``, ``start(...)`` a share of an evaluation's
    episodes, ``receive()`` them, ``close()``. One evaluation at a time.

    The child is ``python -c CHILD`` (``main`` here), not a multiprocessing child: those
    import the script that started the run again (``spawn``), and a script without an
    ``if __name__ == "__main__":`` guard would start a second run there. It runs in a
    session of its own, so a Ctrl-C to the terminal reaches the run alone (which closes it),
    and dies with the run however the run dies."""

    def __init__(self):
        mine, theirs = socket.socketpair()
        src = str(Path(__file__).resolve().parents[2])  # sacrl's folder: importable there
        path = os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH")) if p)
        self.proc = subprocess.Popen(
            [sys.executable, "-c", CHILD, str(theirs.fileno()),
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
                f"runtime.eval_helper: the evaluation's helper process is dropped ({why}); this "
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


def main() -> None:
    """The helper process: ``python -c CHILD FD PID``."""
    serve(Connection(int(sys.argv[1])), int(sys.argv[2]))
