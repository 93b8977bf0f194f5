"""The off-policy loop (sac, sac_v, td3) for K >= 1 seeds, and its builder."""

from sacrl.loops.offpolicy.build import opened_run

__all__ = ["opened_run"]
