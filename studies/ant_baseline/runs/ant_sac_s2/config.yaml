algo:
  _target_: sacrl.algos.sac.make_sac
  _partial_: true
  impl: fused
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
  name: ant
  id: sacrl/AntLegs-v0
  kwargs: {}
  max_episode_steps: null
logger:
  csv: {}
seed: 2
device: cpu
threads: 1
seeds_per_process: 1
total_frames: 300000
init_random_frames: 10000
frames_per_batch: 50
utd_ratio: 1.0
batch_size: 256
buffer_size: 1000000
log_every: 1000
eval_every: 5000
eval_episodes: 10
eval_video: false
video_size:
- 320
- 240
ckpt_every: 10000
env_workers: 1
progress: false
resume: null
init_from: null
