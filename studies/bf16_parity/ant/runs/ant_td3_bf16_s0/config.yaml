algo:
  _target_: sacrl.algos.td3.TD3
  _partial_: true
  hidden_sizes:
  - 400
  - 300
  lr: 0.001
  actor_lr: null
  critic_lr: null
  gamma: 0.99
  tau: 0.005
  policy_noise: 0.2
  noise_clip: 0.5
  policy_delay: 2
  exploration_noise: 0.1
  max_val: 1.0
  precision: bf16
env:
  name: ant
  id: sacrl/AntLegs-v0
  kwargs: {}
  max_episode_steps: null
logger:
  none: {}
runtime:
  device: cpu
  threads: 1
  env_workers: 1
  seeds_per_process: 1
  eval_helper: auto
seed: 0
total_frames: 300000
ckpt_every: 10000
ckpt_keep_every: 0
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
objective:
  metric: eval/return_mean
  last: 3
progress: false
resume: null
branch: null
init_from: null
