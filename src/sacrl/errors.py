"""Errors that end a run before any work with a one-line message (no traceback)."""


class ConfigError(ValueError):
    """A config value that cannot work; the message names the key and the value."""


class MissingDependency(ImportError):
    """An optional package is not installed; the message names the extra to install."""


class FolderInUse(ConfigError):
    """Another live process holds the run folder; the message names it."""


class Diverged(RuntimeError):
    """Training produced a non-finite loss or parameter; the run stops without
    overwriting its last finite checkpoint."""

    def __init__(self, frames: int, what: str):
        super().__init__(f"diverged at frame {frames}: {what} is not finite")
        self.frames = frames
