"""``python -m sacrl [overrides]``: the Hydra entry point (``--help``: sacrl's own page,
``sacrl.cli_help``). Ctrl-C at any moment, while the imports load too, ends with one line
(exit 3, as an interrupted run)."""

from __future__ import annotations

import sys


def main() -> int:
    from sacrl.signals import watch_startup  # signal and threading only

    watch_startup()
    try:
        from sacrl.app import main as app_main

        return app_main()
    except KeyboardInterrupt:
        print("sacrl: interrupted", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
