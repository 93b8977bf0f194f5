# An offline wandb run in <run_dir>/wandb (no network); upload later: wandb sync <run_dir>/wandb/offline-run-*
wandb:
  project: sacrl
  group: null
  name: null
  mode: offline
