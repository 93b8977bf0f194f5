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
# Options that were removed, and why (docs/performance.md, "Measured and removed").
DID_NOT_PAY = "measured, it did not pay on the project's hosts"
REMOVED = {
    "eval_overlap": DID_NOT_PAY,
    "offpolicy.collect_overlap": DID_NOT_PAY,
    "algo.compile": DID_NOT_PAY,
    "algo.precision": "bf16 was faster, but SAC learned less with it on Ant "
    "(studies/bf16_parity); every update is fp32",
}
# Removed keys whose value every run now has: a run folder's config.yaml that holds one
# with that value describes a run of this sacrl, and is read without it (resuming.py).
RETIRED = {"algo.precision": "fp32"}


# logger=csv was removed: metrics.csv is written by every run, so that choice added nothing. A
# run folder written before holds ``logger: {csv: {}}``, which the schema still accepts.
REMOVED_LOGGERS = ("csv",)


def moved_line(key: str, value: object) -> str | None:
    """The error line for an old key (``key=value``) or an old ``logger=`` choice, or None
    for one that did not move."""
    key = key.lstrip("+~")
    if key == "logger" and isinstance(value, str):
        return removed_logger(value)
    if key in MOVED:
        if key.endswith("_generations"):
            return f"{key}={value} is invalid: use {MOVED[key]}= (env frames, not generations)"
        return f"{key}={value} is invalid: {key} moved; use {MOVED[key]}={value}"
    if key in REMOVED:
        return f"{key}={value} is invalid: {key} was removed ({REMOVED[key]}; docs/performance.md)"
    return None


def removed_logger(value: str) -> str | None:
    """The line for ``logger=csv`` (also in a list, ``logger=[csv,tensorboard]``, or a sweep,
    ``logger=csv,wandb``), with the command line that means what it meant."""
    listed = value.startswith("[")
    names = [n.strip() for n in value.strip("[]").split(",")]
    if not any(n in REMOVED_LOGGERS for n in names):
        return None
    rest = [n for n in names if n not in REMOVED_LOGGERS]
    if len(names) > 1 and not listed:  # a sweep over loggers: csv's runs had none
        use = "logger=" + ",".join("none" if n in REMOVED_LOGGERS else n for n in names)
    elif not rest:
        use = "logger=none (the default), or leave logger= out"
    else:  # the loggers of one run: the others
        use = f"logger={rest[0]}" if len(rest) == 1 else f"logger=[{','.join(rest)}]"
    return (
        f"logger={value} is invalid: metrics.csv is always written (reports and resume read "
        f"it), and logger= adds tensorboard or wandb beside it; use {use}"
    )
