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
  tau: 0.01
  alpha: 1.0
  reward_scale: 1.0
  actor_q: min
  precision: fp32
env:
  name: stairs_report
  id: sacrl/AntStairsReport-v0
  kwargs:
    forward_reward_weight: 1.0
    ctrl_cost_weight: 0.5
    healthy_reward: 1.0
    distance_penalty: 1.0
    healthy_min_z: 0.2
    healthy_z_above_target: 2.0
    terminate_when_unhealthy: true
    reset_noise_scale: 0.1
  max_episode_steps: null
  info_keys:
    stair_step: max
    x_position: max
    y_position: max
    z_position: last
    distance_to_target: min
    torso_spread: last
logger:
  csv: {}
runtime:
  device: cpu
  threads: 1
  env_workers: 1
  seeds_per_process: 1
  eval_helper: auto
seed: 0
total_frames: 300000
ckpt_every: 50000
ckpt_keep_every: 0
eval:
  every: 10000
  episodes: 5
  video: false
  video_size:
  - 320
  - 240
offpolicy:
  log_every: 1000
  init_random_frames: 1000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 128
  buffer_size: 1000000
progress: false
resume: null
branch: null
init_from: null
