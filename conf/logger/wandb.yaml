# An offline wandb run in <run_dir>/wandb (no network); upload later: wandb sync <run_dir>/wandb/offline-run-*
# Each metrics row is one wandb step; charts use `frames` as their x-axis (define_metric), so
# two rows at one frame count (the evaluations around a leg switch) are both kept.
# <run_dir>/wandb/run.json keeps the run's id, group, name and next step: a resumed run goes on
# in the same wandb run. group null: the config without the seed ("<algo> on <env>
# <overrides> #<digest of the config>", as sacrl.report groups runs); name null: the same label
# with the seed. A grid sets both itself (the sweep folder, the job's overrides).
wandb:
  _target_: sacrl.loggers.WandbLogger
  project: sacrl
  group: null
  name: null
  mode: offline
