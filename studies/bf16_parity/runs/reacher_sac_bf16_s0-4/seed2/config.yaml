algo:
  _target_: sacrl.algos.sac.SAC
  _partial_: true
  hidden_sizes:
  - 256
  - 256
  lr: 0.0003
  actor_lr: null
  critic_lr: null
  alpha_lr: null
  gamma: 0.99
  tau: 0.005
  alpha_init: 1.0
  learn_alpha: true
  target_entropy: auto
  precision: bf16
env:
  name: reacher
  id: sacrl/Reacher-v0
  kwargs:
    tolerance: null
  max_episode_steps: null
logger:
  none: {}
runtime:
  device: cpu
  threads: 1
  env_workers: 1
  seeds_per_process: 1
  eval_helper: auto
seed: 2
total_frames: 50000
ckpt_every: 10000
ckpt_keep_every: 0
eval:
  every: 2500
  episodes: 10
  video: false
  video_size:
  - 320
  - 240
offpolicy:
  log_every: 1000
  init_random_frames: 1000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
objective:
  metric: eval/return_mean
  last: 3
progress: false
resume: null
branch: null
init_from: null
