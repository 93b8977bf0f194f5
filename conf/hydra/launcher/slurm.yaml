# A seed grid on a SLURM cluster: python -m sacrl -m hydra/launcher=slurm algo=sac,td3 seed=0,1,2,3,4
# Needs the slurm extra (pip install 'sacrl[slurm]': hydra-submitit-launcher). Every job is one
# array task; its torch threads follow cpus_per_task (sacrl counts the cores it may use).
# Override any of these on the command line, e.g. hydra.launcher.partition=gpu.
defaults:
  - submitit_slurm

timeout_min: 720
nodes: 1
tasks_per_node: 1
cpus_per_task: 4
gpus_per_node: 0
mem_gb: 16
partition: null
account: null
qos: null
array_parallelism: 64          # jobs of the grid running at once
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
