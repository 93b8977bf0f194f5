"""The population loop (es) and its rollout workers."""

from sacrl.loops.evolution.loop import opened_run

__all__ = ["opened_run"]
