"""What cannot fit in this machine's memory, refused in one line before it is allocated: the
replay buffer, the networks and the evaluation's env copies. Each need is a lower bound
taken from the sizes the env and the config give, held against the memory available now
(``MemAvailable``, or the cgroup's limit where that is lower), so nothing that could fit
is refused."""

from __future__ import annotations

from pathlib import Path

from sacrl.errors import ConfigError

ADAM_COPIES = 4  # a parameter, its gradient and Adam's two moments


def available_bytes() -> int | None:
    """Memory this process could still take (None where the machine does not say)."""
    have = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                have = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    try:
        limit, used = (Path("/sys/fs/cgroup", n).read_text().strip()
                       for n in ("memory.max", "memory.current"))  # fmt: skip
        if limit != "max":
            room = int(limit) - int(used)
            have = room if have is None else min(have, room)
    except (OSError, ValueError):
        pass
    return have


def gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB" if n >= 2**28 else f"{n / 2**20:.0f} MiB"


def refuse_unfit(setting: str, needed: int, what: str) -> None:
    have = available_bytes()
    if have is not None and needed > have:
        raise ConfigError(
            f"{setting} is invalid: {what} would take at least {gib(needed)}, and this "
            f"machine has {gib(have)} available; choose a smaller value"
        )


def mlp_parameters(sizes: list[int]) -> int:
    """Weights and biases of a fully connected net with these layer widths."""
    return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:], strict=False))


def check_buffer(buffer_size: int, transition_bytes: int) -> None:
    refuse_unfit(f"offpolicy.buffer_size={buffer_size}", buffer_size * transition_bytes,
                 f"the replay buffer ({transition_bytes} bytes a transition)")  # fmt: skip


def check_networks(hidden_sizes, obs_dim: int, act_dim: int) -> None:
    """One Q-network of ``hidden_sizes`` (float32, with its gradient and Adam's moments):
    every algorithm here trains at least that."""
    try:
        sizes = [int(h) for h in hidden_sizes]
    except (TypeError, ValueError):  # not this algorithm's kind of setting
        return
    n = mlp_parameters([obs_dim + act_dim, *sizes, 1])
    refuse_unfit(f"algo.hidden_sizes={sizes}", n * 4 * ADAM_COPIES,
                 f"one network of {n:,} parameters")  # fmt: skip


def check_env_copies(episodes: int, copy_bytes: int) -> None:
    """The lockstep evaluation keeps one env copy an episode."""
    refuse_unfit(f"eval.episodes={episodes}", episodes * copy_bytes,
                 f"one env copy an episode ({gib(copy_bytes)} each)")  # fmt: skip
