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
  precision: fp32
env:
  name: ant_3leg
  id: sacrl/AntLegs-v0
  kwargs:
    disabled_legs:
    - 1
    include_cfrc_ext_in_observation: true
  max_episode_steps: null
  disable_at:
    frames: null
    episodes: null
  info_keys:
    working_legs: last
logger:
  csv: {}
runtime:
  device: cpu
  threads: 1
  seeds_per_process: 1
  env_workers: 1
  eval_helper: false
seed: 0
total_frames: 300000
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
  init_random_frames: 10000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
progress: false
resume: null
init_from: null
