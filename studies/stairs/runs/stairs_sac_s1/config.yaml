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
  tau: 0.01
  alpha_init: 1.0
  learn_alpha: true
  target_entropy: auto
  precision: fp32
env:
  name: stairs
  id: sacrl/AntStairs-v0
  kwargs:
    n_steps: 10
    rise: 0.2
    tread: 1.0
    stair_width: 6.0
    start_distance: 1.0
    top_length: 4.0
    landing_length: 2.0
    target_size: 1.0
    keep_floor: false
    forward_reward_weight: 1.0
    distance_penalty: 1.0
    healthy_reward: 1.0
    ctrl_cost_weight: 0.5
    contact_cost_weight: 0.0
    healthy_z_range:
    - 0.2
    - 1.0
    reach_threshold: 0.75
    terminate_at_target: false
    terminate_when_unhealthy: true
    include_cfrc_ext_in_observation: false
    reset_noise_scale: 0.1
  max_episode_steps: null
  info_keys:
    stair_step: max
    reached_target: max
    torso_spread: last
logger:
  csv: {}
runtime:
  device: cpu
  threads: 1
  seeds_per_process: 1
  env_workers: 1
  eval_helper: false
seed: 1
total_frames: 300000
ckpt_every: 10000
eval:
  every: 10000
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
  batch_size: 128
  buffer_size: 1000000
progress: false
resume: null
init_from: null
