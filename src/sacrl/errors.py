"""Errors that end a run before any work with a one-line message (no traceback)."""


class ConfigError(ValueError):
    """A config value that cannot work; the message names the key and the value."""


class MissingDependency(ImportError):
    """An optional package is not installed; the message names the extra to install."""
