"""threads: null takes the cores that are idle when the run starts, never fewer than one."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sacrl import rundir


@pytest.mark.parametrize("idle,cores,want", [(1.9, 2, 2), (1.1, 2, 1), (0.0, 2, 1), (7.6, 4, 4)])
def test_default_threads_are_the_idle_cores(monkeypatch, idle, cores, want):
    monkeypatch.setattr(rundir, "usable_cores", lambda: cores)
    monkeypatch.setattr(rundir, "idle_cores", lambda interval=0.25: idle)
    assert rundir.default_threads() == want


def test_without_a_reading_every_usable_core(monkeypatch):
    monkeypatch.setattr(rundir, "usable_cores", lambda: 3)
    monkeypatch.setattr(rundir, "idle_cores", lambda interval=0.25: None)
    assert rundir.default_threads() == 3


def test_a_busy_core_is_not_counted_idle():
    """A busy loop takes a core: the idle count is at most the others (plus rounding slack)."""
    import os

    before = rundir.idle_cores(0.5)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        during = rundir.idle_cores(0.5)
    finally:
        busy.kill()
    assert before is not None and during is not None
    assert during <= (os.cpu_count() or 1) - 0.8
