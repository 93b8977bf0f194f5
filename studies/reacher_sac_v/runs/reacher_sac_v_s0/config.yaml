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
  reward_scale: 5.0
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
seed: 0
device: cpu
threads: 1
seeds_per_process: 1
total_frames: 130000
log_every: 1000
eval_every: 5000
eval_episodes: 10
eval_video: false
video_size:
- 320
- 240
ckpt_every: 10000
offpolicy:
  init_random_frames: 0
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
  env_workers: 1
progress: false
resume: null
init_from: null
