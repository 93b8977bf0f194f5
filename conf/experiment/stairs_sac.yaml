# @package _global_
# Report 004: SAC on Ant climbing ten stairs to a target block.
#   python -m sacrl +experiment=stairs_sac
# Report 004's SAC: batch 128, buffer 1e6, lr 3e-4, hidden 256 (two layers), gamma 0.99,
# tau 0.01, seed 42, 1e6 steps. It names no temperature: learned, from 1.0 (SAC's default),
# target entropy -dim(A). Evaluation logs eval/stair_step (mean highest step reached),
# eval/stair_step_max and eval/reached_target (success rate).
defaults:
  - override /algo: sac
  - override /env: stairs

algo:
  hidden_sizes: [256, 256]
  lr: 3.0e-4
  gamma: 0.99
  tau: 0.01

seed: 42
total_frames: 1000000
offpolicy:
  init_random_frames: 10000   # not in the report; the SAC papers' 10k random steps
  buffer_size: 1000000
  batch_size: 128
eval:
  every: 10000
  episodes: 10
ckpt_every: 50000
