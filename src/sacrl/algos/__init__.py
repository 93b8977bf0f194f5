"""One file per algorithm; each exposes a class with ``policy``, ``update``, ``state_dict``."""
