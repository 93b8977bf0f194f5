"""Torch's thread count around the small forwards that should not use a second thread.

The evaluation's forwards (at most ``eval.episodes`` rows) gain nothing from a second OpenMP
thread, and at two they cost: MKL rounds a batch of rows and one row differently on some
hosts, so the episodes could not run side by side.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Torch ops of the calling thread on one OpenMP thread inside, its count restored
    after. OpenMP (and PyTorch's MKL setting) keep the count per thread, so other threads'
    counts are untouched."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)
