# @package _global_
# Report 000: SAC with a value network on Reacher with a terminal state at the target.
#   python -m sacrl +experiment=reacher_sac_v
# Report: lr 3e-4 (actor, critics, value), gamma 0.99, tau 0.005, 256-256, batch 256,
# reward scale as the temperature knob, tolerance delta = 0.0001; it reported -39 at
# episode 1, about -12 at 77k steps and about -4 at 126k steps (50-step episodes).
defaults:
  - override /algo: sac_v
  - override /env: reacher

algo:
  hidden_sizes: [256, 256]
  lr: 3.0e-4
  gamma: 0.99
  tau: 0.005
  alpha: 1.0
  # The report names no value. 5 is the SAC-V paper's scale for Ant and the other
  # mid-sized Gym tasks (Humanoid used more): alpha = 1/5 = 0.2, the usual fixed SAC
  # temperature. On Reacher-v5 (no tolerance, 50k frames, 3 seeds) it gave -4.59 at 50k
  # against -6.90 at scale 1 (bench/results/learning.md, sac_v_rs5 and sac_v).
  reward_scale: 5.0

env:
  kwargs:
    tolerance: 0.0001

total_frames: 130000       # the report went to 126k steps; ~30-60 min on a 2-core machine
offpolicy:
  init_random_frames: 0      # learning starts once one batch is stored, as in the report
  frames_per_batch: 50       # one episode, then 50 updates (one update per env step)
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
eval:
  every: 5000
  episodes: 10
