algo:
  _target_: sacrl.algos.es.make_es
  _partial_: true
  loop: evolution
  seed: 42
  population: 256
  hidden_sizes:
  - 40
  - 40
  activation: relu
  sigma: 0.1
  sigma_decay: 0.99
  sigma_decay_every: 20
  sigma_min: 0.0
  mirrored: false
  fitness: zscore
  optimizer: sgd
  lr: 0.06
  momentum: 0.0
  weight_decay: 0.0
  obs_norm: false
  eval_every_generations: 10
  backend: local
  workers: 1
  lockstep_members: 64
  ray_address: null
env:
  name: ant
  id: sacrl/AntLegs-v0
  kwargs: {}
  max_episode_steps: null
logger:
  csv: {}
runtime:
  device: cpu
  threads: 1
  seeds_per_process: 1
  env_workers: 1
  eval_helper: false
seed: 42
total_frames: 25108021
ckpt_every: 50000
eval:
  episodes: 10
  video: false
  video_size:
  - 320
  - 240
offpolicy:
  log_every: 1000
  init_random_frames: 1000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
progress: false
resume: null
init_from: null
