"""Keys that moved or were removed: an old name gets one line that names the new one."""

from __future__ import annotations

# old name -> new name (``app.main`` checks the command line, ``validate`` a config file)
MOVED = {
    "eval_every": "eval.every",
    "eval_episodes": "eval.episodes",
    "eval_video": "eval.video",
    "video_size": "eval.video_size",
    "log_every": "offpolicy.log_every",
    "device": "runtime.device",
    "threads": "runtime.threads",
    "seeds_per_process": "runtime.seeds_per_process",
    "eval_split": "runtime.eval_helper",
    "offpolicy.env_workers": "runtime.env_workers",
    "algo.eval_every_generations": "eval.every",  # in env frames now, not generations
}
OFFPOLICY = ("init_random_frames", "frames_per_batch", "utd_ratio", "batch_size", "buffer_size")
MOVED.update({key: f"offpolicy.{key}" for key in OFFPOLICY})
# Options that were removed: measured, they did not pay (docs/performance.md).
REMOVED = ("eval_overlap", "offpolicy.collect_overlap", "algo.compile")


def moved_line(key: str, value: object) -> str | None:
    """The error line for an old key (``key=value``), or None for a key that did not move."""
    key = key.lstrip("+~")
    if key in MOVED:
        if key.endswith("_generations"):
            return f"{key}={value} is invalid: use {MOVED[key]}= (env frames, not generations)"
        return f"{key}={value} is invalid: {key} moved; use {MOVED[key]}={value}"
    if key in REMOVED:
        return (
            f"{key}={value} is invalid: {key} was removed (measured, it did not pay on the "
            "project's hosts; docs/performance.md)"
        )
    return None
