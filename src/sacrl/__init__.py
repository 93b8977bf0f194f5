"""sacrl: Hydra-configured continuous-control RL experiments on TorchRL."""

__version__ = "0.3.0"
