algo:
  _target_: sacrl.algos.sac.make_sac
  _partial_: true
  impl: fused
  hidden_sizes:
  - 8
  - 8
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
  name: reacher
  id: sacrl/Reacher-v0
  kwargs:
    tolerance: null
  max_episode_steps: null
logger:
  csv: {}
seed: 0
device: cpu
threads: 1
seeds_per_process: 1
total_frames: 100
init_random_frames: 50
frames_per_batch: 25
utd_ratio: 1.0
batch_size: 16
buffer_size: 200
log_every: 50
eval_every: 100
eval_episodes: 1
eval_video: false
video_size:
- 320
- 240
ckpt_every: 100
env_workers: 1
progress: false
resume: null
init_from: null
