# @package _global_
# Report 004's SAC-V on report 004's own stairs (env stairs_report: the pyramid, +x forward
# reward, absolute health range and 10000-step episodes of its code), the algorithm of
# stairs_sac_v (Table I and the code it names: batch 128, tau 0.01, lr 3e-4, 256-256,
# alpha 1, reward scale 1, buffer 1e6, 1000 random frames first).
#   python -m sacrl +experiment=stairs_report_sac_v
#   python -m sacrl -m +experiment=stairs_report_sac_v seed=42,43 runtime.threads=1
# Budget 300k frames (issue 38's stage; the report ran 1e6, Table I). The report has no
# evaluation (its figure is the mean return of the last 100 training episodes: train/return
# here); this evaluates the mean action every 10k frames on 5 episodes, not 10, because an
# episode that does not fall off lasts 10000 steps.
defaults:
  - override /algo: sac_v
  - override /env: stairs_report

algo:
  hidden_sizes: [256, 256]   # Table I: hidden 256; two hidden layers as in the named code
  lr: 3.0e-4                 # Table I (actor, both Qs and V)
  gamma: 0.99                # Table I
  tau: 0.01                  # Table I (the code's soft_tau 1e-2)
  alpha: 1.0                 # the code's V target min Q - log pi
  reward_scale: 1.0          # the code uses the reward as it is

seed: 42                     # Table I (run_sac.py lists it but seeds nothing with it)
total_frames: 300000         # issue 38's budget for this stage (Table I: 1e6)
offpolicy:
  init_random_frames: 1000   # run_sac.py:315: random actions until step 1000
  buffer_size: 1000000       # Table I
  batch_size: 128            # Table I
eval:
  every: 10000
  episodes: 5                # up to 10000 steps each (the registration's limit)
ckpt_every: 50000
