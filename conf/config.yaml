# sacrl: one experiment = algo + env + loggers + the settings below; placement on the
# machine (device, threads, ...) is the runtime group (conf/runtime/).
defaults:
  - algo: sac
  - env: reacher
  - logger: none         # where metrics go beside metrics.csv (always written): tensorboard, wandb
  - runtime: default
  - _self_

seed: 0

# The budget and the checkpoint period, in env frames, for every algorithm.
total_frames: 20000
ckpt_every: 10000          # ckpt/last.pt (also written at the end and on Ctrl-C/SIGTERM)
ckpt_keep_every: 0         # a multiple of ckpt_every: those checkpoints also kept as
                           # ckpt/at_<frames>.pt, points to branch from (0 = none)

eval:                      # the deterministic evaluation, in both loops
  every: 2500              # env frames between evaluations (0 = never); ES evaluates after
                           # the generation that crosses a multiple
  episodes: 10
  video: false             # also one MP4 of the deterministic policy per evaluation, in
                           # videos/ (and in the wandb run with logger=wandb)
  video_size: [320, 240]   # width, height of those videos

# The off-policy loop (sac, sac_v, td3 and the TorchRL losses); algo=es has its own keys
# in algo (conf/algo/es.yaml) and writes a row every generation. In env frames.
offpolicy:
  log_every: 1000          # a row of metrics.csv
  init_random_frames: 1000 # uniform random actions before learning starts
  frames_per_batch: 50     # frames collected between rounds of updates
  utd_ratio: 1.0           # gradient updates per env frame
  batch_size: 256          # replay minibatch
  buffer_size: 1000000     # replay capacity (transitions)

objective:                 # what the job returns to a sweeper (hydra/sweeper=optuna): the
  metric: eval/return_mean #   mean of this metrics.csv column's last N values (a seed group:
  last: 3                  #   over its seeds too); nothing for a run that did not finish

progress: auto             # progress bar: auto (only on a terminal) | true | false
resume: null               # a run folder to continue: python -m sacrl resume=outputs/...
branch: null               # a run folder (or <folder>@<frames>) whose whole state a NEW run
                           # continues from, in its own folder, with the env's leg schedule,
                           # the budget and the periods free to change (docs/run-folder.md)
init_from: null            # a run folder or checkpoint whose algo state (networks, temperature,
                           # optimisers) a NEW run starts from, with a fresh buffer and counters;
                           # ignored when resuming (resume wins)

hydra:
  callbacks:
    check_first:   # the config is checked before Hydra makes the run folder
      _target_: sacrl.app.CheckFirst
    grid:          # a grid's summary (grid.md in the sweep folder), stop and exit code
      _target_: sacrl.grid.GridRecord
  run:
    dir: ${sacrl_run_dir:${resume},outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${sacrl_unique:}}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${sacrl_job_dir:${hydra.job.num},${hydra.overrides.task},${hydra.sweep.dir}}  # seed=1
  output_subdir: ${sacrl_hydra_subdir:${resume}}
  job:
    chdir: false
