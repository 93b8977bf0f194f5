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
  compile: false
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
seed: 1
device: cpu
threads: 1
seeds_per_process: 1
total_frames: 300000
log_every: 1000
eval_every: 5000
eval_episodes: 10
eval_video: false
video_size:
- 320
- 240
eval_overlap: false
ckpt_every: 10000
offpolicy:
  init_random_frames: 10000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
  env_workers: 1
  collect_overlap: false
progress: false
resume: null
init_from: null
