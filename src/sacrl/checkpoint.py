"""Checkpoints: written atomically (temp file, fsync, rename), so a kill mid-write never
spoils the previous one, and carrying a SHA-256 of their bytes, checked on load, so a
truncated file or a flipped bit is found instead of trained on. Holds everything an exact
resume needs. ``last.pt``'s previous version is kept as ``prev.pt``, the fallback when the
last one is damaged."""

from __future__ import annotations

import hashlib
import io
import logging
import os
import random
from pathlib import Path

import numpy as np
import torch

from sacrl.errors import ConfigError

LAST, BEST, PREV = "last.pt", "best.pt", "prev.pt"
MAGIC = b"sacrl-checkpoint sha256 "  # then 64 hex digits, a newline and torch.save's bytes
log = logging.getLogger("sacrl")


class DamagedCheckpoint(ConfigError):
    """A checkpoint that fails its checksum or cannot be read."""


class IncompatibleCheckpoint(ConfigError):
    """A whole checkpoint this installation cannot read: written with other versions of
    MuJoCo (the env snapshot pickles its ``MjData``, whose format changes between MuJoCo
    releases) or of torch. Not damage: the previous checkpoint would fail the same way."""

    def __init__(self, path, err: Exception):
        import mujoco

        super().__init__(
            f"{path} cannot be read here ({type(err).__name__}: {str(err)[:80]}): it was "
            f"written with other versions of MuJoCo or torch than these (mujoco "
            f"{mujoco.__version__}, torch {torch.__version__}); continue it with the versions "
            "that wrote it (pip install mujoco==<that version>)"
        )


def save_atomic(state: dict, path: str | Path, keep_previous: bool = False) -> None:
    """Write ``state`` to ``path`` with its checksum; with ``keep_previous`` the file it
    replaces stays as ``prev.pt`` beside it (a hard link, so some checkpoint is always
    whole on disk). A failed write (a full disk) leaves no partial file behind."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    torch.save(state, buffer)
    payload = buffer.getvalue()
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n")
            f.write(payload)
            f.flush()
            os.fsync(f.fileno())
        if keep_previous and path.exists():
            prev = path.with_name(PREV + ".tmp")
            prev.unlink(missing_ok=True)
            os.link(path, prev)
            os.replace(prev, path.with_name(PREV))
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def load(path: str | Path) -> dict:
    """A checkpoint, its checksum checked (files written before checksums load as they are)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise DamagedCheckpoint(f"{path} cannot be read: {err.strerror}") from None
    verified = data.startswith(MAGIC)
    if verified:
        head = len(MAGIC) + 65
        digest, data = data[len(MAGIC) : head - 1].decode(errors="replace"), data[head:]
        if hashlib.sha256(data).hexdigest() != digest:
            raise DamagedCheckpoint(f"{path} is damaged: its checksum does not match")
    try:
        return torch.load(io.BytesIO(data), map_location="cpu", weights_only=False)
    except Exception as err:  # a truncated or foreign file: pickle, zip or torch errors
        if verified or "mjModel" in str(err) or "mjData" in str(err):
            raise IncompatibleCheckpoint(path, err) from None
        raise DamagedCheckpoint(f"{path} is damaged: {type(err).__name__}") from None


def load_last(ckpt_dir: str | Path) -> dict | None:
    """``last.pt`` of a run, or, when it is damaged, ``prev.pt`` with a warning; None when
    there is neither; one line naming both when both are damaged."""
    last, prev = Path(ckpt_dir) / LAST, Path(ckpt_dir) / PREV
    if not last.exists() and not prev.exists():
        return None
    try:
        return load(last)
    except DamagedCheckpoint as err:
        if not prev.exists():
            raise
        log.warning("%s; resuming from the previous checkpoint %s", err, prev)
        try:
            return load(prev)
        except DamagedCheckpoint as err2:
            raise DamagedCheckpoint(f"{err}, and {err2}") from None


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
