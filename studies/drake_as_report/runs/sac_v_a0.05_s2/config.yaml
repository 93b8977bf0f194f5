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
  alpha: 0.05
  reward_scale: 1.0
  actor_q: min
  precision: fp32
env:
  name: drake_reach_as_report
  id: sacrl/DrakeReachAsReport-v0
  kwargs:
    max_val: 0.1
    success_tolerance: 0.1
    goal:
    - 0.85
    - 0.0
    - 0.31
    start_low:
    - 0.05
    - -0.1
    - 0.5
    start_high:
    - 0.5
    - 0.1
    - 0.5
    failure_reward: -50.0
    respect_velocity_limits: false
  max_episode_steps: 75
  info_keys:
    is_success: last
    distance: last
    mean_distance: last
    sim_failures: last
logger:
  csv: {}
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
  every: 5000
  episodes: 20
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
branch: null
init_from: null
