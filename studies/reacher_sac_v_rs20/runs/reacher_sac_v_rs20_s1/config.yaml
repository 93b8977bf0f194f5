algo:
  _target_: sacrl.algos.sac_v.SACV
  _partial_: true
  hidden_sizes:
  - 256
  - 256
  lr: 0.0003
  actor_lr: null
  critic_lr: null
  value_lr: null
  gamma: 0.99
  tau: 0.005
  alpha: 1.0
  reward_scale: 20
  actor_q: min
  precision: fp32
env:
  name: reacher
  id: sacrl/Reacher-v0
  kwargs:
    tolerance: 0.0001
  max_episode_steps: null
logger:
  csv: {}
runtime:
  device: cpu
  threads: 1
  env_workers: 1
  seeds_per_process: 1
  eval_helper: auto
seed: 1
total_frames: 130000
ckpt_every: 10000
eval:
  every: 5000
  episodes: 10
  video: false
  video_size:
  - 320
  - 240
offpolicy:
  log_every: 1000
  init_random_frames: 0
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
progress: false
resume: null
init_from: null
