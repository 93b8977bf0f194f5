"""Ctrl-C, SIGTERM and SIGHUP (a closed terminal or ssh session) ask the loop to stop at the
end of its iteration, so it can write a final checkpoint and flush every logger. A second
Ctrl-C stops at once."""

from __future__ import annotations

import signal
import threading


class GracefulStop:
    def __init__(self):
        self._flag = False
        self._previous: dict = {}

    def requested(self) -> bool:
        return self._flag

    def _handle(self, signum, frame):
        if self._flag and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self._flag = True

    def __enter__(self) -> GracefulStop:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
