# @package _global_
# Report 004: OpenAI-ES on Ant climbing ten stairs to a target block, against SAC
# (+experiment=stairs_sac_v, the report's SAC with a value network; stairs_sac is SAC with a
# learned temperature) on the same env and evaluation:
#   python -m sacrl +experiment=stairs_es
#   python -m sacrl -m +experiment=stairs_sac_v,stairs_es seed=0,1   # the comparison, 2 seeds
# Both runs log `frames` (env frames consumed), eval/return_mean, eval/stair_step(_max) and
# eval/reached_target, so `python -m sacrl.report <multirun folder>` puts them on one x-axis.
# Report 004's ES (Table II and its public code): population 256, noise std 0.1, 40-40 ReLU
# with tanh output, lr 0.06, z-score fitness, no mirrored sampling, sigma x0.99 every 20
# iterations, the mean policy evaluated every 10 iterations on 10 episodes, 1000-step
# episodes (the env's own limit). The report names no optimiser, weight decay or observation
# normalisation: plain SGD (the update of its Algorithm 1) and neither of the others here.
# Budget: 100 generations or more, so that the every-10-generations evaluation runs at least
# 10 times (at 1e6 frames, SAC's budget, ES got about 4 generations and never evaluated).
# A generation costs at most 256 x 1000 = 256,000 frames (every member's episode runs to the
# time limit) and fewer when ants fall: 25.6M frames give at least 100 generations, 25.6x
# the SAC presets' 1e6 frames (the report's 1000 sessions are up to 256M frames:
# total_frames=256000000). At Ant's raw speed (FACTS: about 3.4k env steps/s a core) 25.6M
# frames are an hour of both cores of a 2-core machine at best; the stairs' contacts and the
# policy add to it.
defaults:
  - override /algo: es
  - override /env: stairs

algo:
  population: 256
  sigma: 0.1
  sigma_decay: 0.99
  sigma_decay_every: 20
  hidden_sizes: [40, 40]
  activation: relu
  mirrored: false
  fitness: zscore
  optimizer: sgd
  lr: 0.06
  weight_decay: 0.0
  obs_norm: false

seed: 42
total_frames: 25600000    # >= 100 generations (see above)
eval:
  every: 1000000           # env frames (the report evaluated every 10 generations; one is at
                           # most 256 members x 1000 steps = 256,000 frames)
  episodes: 10
ckpt_every: 50000
