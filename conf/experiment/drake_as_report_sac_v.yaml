# @package _global_
# Report 002's SAC (with a value network, the code's sac.py) on report 002's own task (env
# drake_reach_as_report), at a FIXED temperature:
#   python -m sacrl +experiment=drake_as_report_sac_v algo.alpha=0.01 seed=0
# The report: temperatures "usually low (0.01-0.2)", five runs that never converged. Its
# code (branch rl_sac, main.py): 256-256 (L35), lr 3e-4 for actor, critics and value (L25),
# gamma 0.99 (L21), tau 0.005 (L23), batch 256 (L31), buffer 1e6 (L41), one update per env
# step (L37) once the buffer holds a batch (L93), no random warm-up (it acts with the policy
# from the first step: init_random_frames 0), no reward scale, alpha fixed (L27, default
# 0.2; its runs were named alpha 05 and alpha 2). Here alpha 0.05 by default; the study runs
# 0.01, 0.05 and 0.2. Not reproduced: the code masks the 75-step time limit as terminal
# (main.py L91; sacrl bootstraps there), its tanh correction of log pi uses the scaled
# action, so it nearly vanishes (model.py L100-103; sacrl's is exact), and its 1e-3 penalties
# on the policy's mean and log std (sac.py L124-127).
# Budget: 5e4 frames, 20 deterministic episodes every 5,000 frames, as drake_as_report_td3.
defaults:
  - drake_report_schedule
  - override /algo: sac_v
  - override /env: drake_reach_as_report
  - _self_

algo:
  hidden_sizes: [256, 256]
  lr: 3.0e-4
  gamma: 0.99
  tau: 0.005
  alpha: 0.05
  reward_scale: 1.0
  actor_q: min   # sac.py L103, L121: the policy loss uses min(Q1, Q2)

total_frames: 50000
offpolicy:
  init_random_frames: 0
  batch_size: 256
  buffer_size: 1000000
eval:
  every: 5000
  episodes: 20
