"""Checkpoints: written atomically (temp file, fsync, rename), so a kill mid-write never
spoils the previous one, and carrying a SHA-256 of their bytes, checked on load, so a
truncated file or a flipped bit is found instead of trained on. Holds everything an exact
resume needs. ``last.pt``'s previous version is kept as ``prev.pt``, the fallback when the
last one is damaged.

Loading runs no code from the file: ``torch.load(weights_only=True)``, whose unpickler builds
only tensors, containers, numbers and strings, TensorDicts (tensordict registers its own
types) and the few types named in ``SAFE_TYPES``. A file that asks for anything else (a
pickle crafted to call ``os.system``) is refused before any of it is built."""

from __future__ import annotations

import hashlib
import io
import logging
import os
import pickle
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


class UnsafeCheckpoint(ConfigError):
    """A file that would build something a checkpoint never holds: refused unread."""

    def __init__(self, path, foreign: list[str]):
        asks = ", ".join(foreign[:3]) or "a type outside the allowed ones"
        if foreign and all(name.startswith("sacrl.") for name in foreign):
            line = (
                f"{path} was written by an earlier sacrl: it holds {asks}, which "
                "checkpoints no longer hold; continue it with the sacrl that wrote it"
            )
        else:
            line = (
                f"{path} is not a sacrl checkpoint: loading it would call {asks}, which "
                "no checkpoint holds (a file made to run code?); nothing was loaded"
            )
        super().__init__(line)


def safe_types() -> list:
    """What a checkpoint may hold beyond torch's and TensorDict's own types: numpy arrays
    (the RNG states, ES's observation statistics) and MuJoCo's ``MjData`` (an env
    mid-episode; its state is a byte string that MuJoCo's own code parses, not a pickle)."""
    import mujoco
    import tensordict  # noqa: F401 - registers its own types with torch's weights-only loader
    from numpy._core.multiarray import _reconstruct

    dtypes = ("float64", "float32", "int64", "int32", "uint32", "uint8", "bool")
    return [_reconstruct, np.ndarray, np.dtype, *(type(np.dtype(t)) for t in dtypes),
            mujoco.MjData]  # fmt: skip


def _foreign(payload: bytes) -> list[str]:
    """The globals a torch.save file asks for that ``safe_types`` and torch do not allow."""
    allowed = {f"{t.__module__}.{t.__qualname__}" for t in safe_types()}
    try:
        wanted = torch.serialization.get_unsafe_globals_in_checkpoint(io.BytesIO(payload))
    except Exception:  # not a torch zip file at all
        return []
    return sorted(set(wanted) - allowed)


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


SWITCH_PREFIX = "switch_"  # ckpt/switch_<frames>.pt: the state right before an env switch


def keep_copy(path: Path, frames: int) -> Path:
    """``ckpt/at_<frames>.pt``: the checkpoint just written, kept (a hard link: no copy)."""
    kept = path.with_name(f"at_{frames:09d}.pt")
    kept.unlink(missing_ok=True)
    os.link(path, kept)
    return kept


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
    foreign = _foreign(data)
    if foreign:
        raise UnsafeCheckpoint(path, foreign)
    try:
        with torch.serialization.safe_globals(safe_types()):
            return torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:  # its pickle is whole but not what torch.save writes
        if verified:
            raise UnsafeCheckpoint(path, []) from None
        raise DamagedCheckpoint(f"{path} is damaged: {type(err).__name__}") from None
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
