algo:
  _target_: sacrl.algos.sac.SAC
  _partial_: true
  hidden_sizes:
  - 400
  - 300
  lr: 0.001
  actor_lr: null
  critic_lr: null
  alpha_lr: null
  gamma: 0.99
  tau: 0.005
  alpha_init: 0.05
  learn_alpha: true
  target_entropy: auto
  precision: fp32
env:
  name: drake_reach_hard
  id: sacrl/DrakeReach-v0
  kwargs:
    max_val: 0.2
    success_tolerance: 0.1
    squared_distance: false
    workspace_low:
    - 0.3
    - -0.6
    - 0.15
    workspace_high:
    - 0.6
    - 0.6
    - 0.7
    respect_velocity_limits: true
    terminate_on_success: false
    min_goal_distance: 0.9
  max_episode_steps: 75
  info_keys:
    is_success: max
    distance: last
    mean_distance: last
logger:
  csv: {}
runtime:
  device: cpu
  threads: 1
  env_workers: 1
  seeds_per_process: 1
  eval_helper: auto
seed: 5
total_frames: 10000
ckpt_every: 10000
ckpt_keep_every: 0
eval:
  every: 2000
  episodes: 20
  video: false
  video_size:
  - 320
  - 240
offpolicy:
  log_every: 1000
  init_random_frames: 1000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 100
  buffer_size: 100000
progress: false
resume: null
branch: null
init_from: null
