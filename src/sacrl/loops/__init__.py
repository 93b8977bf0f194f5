"""The training loops: ``offpolicy`` (sac, sac_v, td3) and ``evolution`` (es). Neither imports
the other; what both use is in ``common``."""
