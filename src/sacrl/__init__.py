"""sacrl: Hydra-configured continuous-control RL experiments on TorchRL."""

import os

# OpenMP threads that wait spin by default, and on a machine with other work running they
# take the cores the work needs (300 updates: 677 s against 45 s with one thread). Passive
# waiting costs nothing measurable on an idle machine (bench/results/threads.md). Set here,
# before torch loads its OpenMP runtime; an OMP_WAIT_POLICY already set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"
