"""The parts of ``python -m sacrl.report``: finding runs, statistics over seeds, plots."""
