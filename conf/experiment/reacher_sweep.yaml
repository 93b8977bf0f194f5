# @package _global_
# Tune two SAC settings on Reacher with Optuna (hydra-optuna-sweeper, TPE): 8 trials of
# 10k frames, each trial 2 seeds in one process, the objective the mean of the last 3
# evaluations averaged over both seeds (conf/config.yaml's objective):
#   python -m sacrl -m +experiment=reacher_sweep
# The best trial's values land in the sweep folder's optimization_results.yaml, each
# trial in a folder named by its values; hydra.sweeper.n_trials=... changes the budget.
# A trial that fails or diverges returns nothing and is recorded as failed (the sweep goes on).
defaults:
  - override /hydra/sweeper: optuna
  - override /algo: sac
  - override /env: reacher

total_frames: 10000
eval:
  every: 2500
  episodes: 10
runtime:
  seeds_per_process: 2       # seeds seed and seed+1 in one stacked update

hydra:
  sweeper:
    direction: maximize      # the objective is a return
    study_name: reacher_sac
    n_trials: 8
    n_jobs: 1
    max_failure_rate: 1.0    # a failed trial is recorded as failed, the others still run
    sampler:
      seed: 0
    params:
      algo.lr: tag(log, interval(1e-4, 3e-3))
      algo.tau: interval(0.002, 0.05)
