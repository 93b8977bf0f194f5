# sacrl: one experiment = algo + env + loggers + the loop settings below.
defaults:
  - algo: sac
  - env: reacher
  - logger: csv
  - _self_

seed: 0
device: cpu            # cpu | cuda | cuda:N
threads: null          # torch threads for this run; null = the cores idle when it starts
seeds_per_process: 1   # K > 1: seeds seed..seed+K-1 trained in this one process (sac, td3, sac_v),
                       # one stacked update for all; each seed writes its own run folder
                       # seed<s>/ inside this run's folder, as a lone run would

# Budgets and periods, in env frames, for every algorithm.
total_frames: 20000
log_every: 1000            # a row of metrics.csv
eval_every: 2500           # deterministic evaluation (also a row)
eval_episodes: 10
eval_video: false          # also one MP4 of the deterministic policy per evaluation, in
                           # videos/ (and in the wandb run with logger=wandb)
video_size: [320, 240]     # width, height of those videos
eval_overlap: false        # evaluate while training goes on (the off-policy loop): thread (in
                           # this process) | process (a child; true means the same) | false;
                           # the same numbers either way, rows written when they come in
eval_split: auto           # the in-loop evaluation's episodes shared with a second process
                           # (the same numbers, ~1.8x faster on Ant): auto = with 2+ threads
                           # and evaluations of 2000+ env steps (Ant, not Reacher) | true | false
ckpt_every: 10000          # ckpt/last.pt (also written at the end and on Ctrl-C/SIGTERM)

# The off-policy loop (sac, sac_v, td3 and the TorchRL losses); algo=es has its own keys
# in algo (conf/algo/es.yaml). In env frames.
offpolicy:
  init_random_frames: 1000 # uniform random actions before learning starts
  frames_per_batch: 50     # frames collected between rounds of updates
  utd_ratio: 1.0           # gradient updates per env frame
  batch_size: 256          # replay minibatch
  buffer_size: 1000000     # replay capacity (transitions)
  env_workers: 1           # training env copies: 1 = in this process; N > 1 = a TorchRL
                           # ParallelEnv of N worker processes (frames_per_batch % N == 0;
                           # resume then starts new episodes instead of continuing them)
  collect_overlap: false    # true: collect the next batch while the updates run, acting with
                           # the policy of one batch of updates earlier (deterministic, but
                           # not what false learns; sac, sac_v, td3, one seed a process)

progress: auto             # progress bar: auto (only on a terminal) | true | false
resume: null               # a run folder to continue: python -m sacrl resume=outputs/...
init_from: null            # a run folder or checkpoint whose algo state (networks, temperature,
                           # optimisers) a NEW run starts from, with a fresh buffer and counters;
                           # ignored when resuming (resume wins)

hydra:
  callbacks:
    check_first:   # the config is checked before Hydra makes the run folder
      _target_: sacrl.app.CheckFirst
  run:
    dir: ${sacrl_run_dir:${resume},outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${sacrl_unique:}}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  output_subdir: ${sacrl_hydra_subdir:${resume}}
  job:
    chdir: false
