"""Checkpoints: written atomically (temp file, fsync, rename), so a kill mid-write never
spoils the previous one. Holds everything an exact resume needs."""

from __future__ import annotations

import os
import random
from pathlib import Path

import numpy as np
import torch

LAST, BEST = "last.pt", "best.pt"


def save_atomic(state: dict, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(path: str | Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=False)


def find_checkpoint(path: str | Path, which: str = LAST) -> Path:
    """A checkpoint file, or the ``which`` checkpoint of a run folder."""
    path = Path(path)
    if path.is_file():
        return path
    candidate = path / "ckpt" / which
    if not candidate.exists():
        raise FileNotFoundError(f"no checkpoint {candidate}: is {path} a sacrl run folder?")
    return candidate


def rng_state() -> dict:
    return {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),
        "python": random.getstate(),
    }


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def buffer_state(buffer) -> dict:
    """Only the filled part of the storage, in storage order, plus the writer's cursor."""
    n = len(buffer)
    return {"data": buffer[:n].clone() if n else None, "writer": buffer._writer.state_dict()}


def load_buffer_state(buffer, state: dict) -> None:
    if state["data"] is not None:
        buffer.extend(state["data"])
    buffer._writer.load_state_dict(state["writer"])
