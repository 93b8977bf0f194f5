"""``python -m sacrl [overrides]``: the Hydra entry point."""

from __future__ import annotations

import sys

from sacrl.app import main

if __name__ == "__main__":
    sys.exit(main())
