"""Ctrl-C, SIGTERM, SIGHUP (a closed terminal or ssh session), SIGUSR1 and SIGUSR2 (a
cluster's warning before a time limit or a preemption) ask the loop to stop at the end of
its iteration, so it can write a final checkpoint and flush every logger. A second Ctrl-C
stops at once.

While ``python -m sacrl`` starts up (imports, the run's envs and networks), Ctrl-C stops it
at once with a KeyboardInterrupt, and is recorded too (``watch_startup``; SIGTERM and
SIGHUP keep their default, ending the process): a
KeyboardInterrupt raised inside a library's import can be swallowed there (the run then
went on to its end, exit 0) or come out as another error (exit 1). The record makes both
end as an interrupted start (one line, exit 3).

``die_with_parent`` ends a worker process (ES's population, the evaluation's helper) with
the run that started it, however the run dies.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import threading
import time

# SIGUSR1 and SIGUSR2: what SLURM (--signal) and submitit send before a time limit or a
# preemption. A handler that was there before (submitit's, which requeues the job) is
# called once the run has stopped and written its checkpoint.
REQUEUE = (signal.SIGUSR1, signal.SIGUSR2)
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, *REQUEUE)
_startup = {"requested": False}


def watch_startup() -> None:
    """Until the loop's ``GracefulStop`` takes over: Ctrl-C raises KeyboardInterrupt and is
    recorded (``stop_requested_at_startup``)."""

    def handle(signum, frame):
        _startup["requested"] = True
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handle)


def stop_requested_at_startup() -> bool:
    return _startup["requested"]


class GracefulStop:
    def __init__(self):
        self._flag = False
        self._previous: dict = {}
        self._received: int | None = None

    def requested(self) -> bool:
        return self._flag

    def _handle(self, signum, frame):
        if self._flag and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self._flag = True
        self._received = signum

    def __enter__(self) -> GracefulStop:
        """Takes over from ``watch_startup``: a request made while starting up that a library
        swallowed stops the loop at its first check (and is used up: the next job of a grid
        starts anew)."""
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handle)
        self._flag, _startup["requested"] = self._flag or _startup["requested"], False
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        before = self._previous.get(self._received)
        if self._received in REQUEUE and callable(before):
            before(self._received, None)  # e.g. submitit's: requeue, the checkpoint written


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """End this worker when its parent dies, however it dies (kill -9 included): a forked
    worker holds both ends of its pipe, so it would wait for work forever. Linux: the kernel
    sends SIGKILL (prctl PR_SET_PDEATHSIG); elsewhere a thread watches the parent's pid."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL) != 0:
            raise OSError(ctypes.get_errno(), "prctl")
    except (OSError, AttributeError):
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    if os.getppid() != parent_pid:  # it died before the signal was armed
        os._exit(1)


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(1.0)
    os._exit(1)
