# @package _global_
# Report 004's SAC: SAC with a value network on Ant climbing ten stairs to a target block.
#   python -m sacrl +experiment=stairs_sac_v
#   python -m sacrl -m +experiment=stairs_sac_v,stairs_es seed=0,1   # against ES (report 004)
# It is SAC-V (Haarnoja et al. 2018a): the report's Algorithm 1 updates V, both Qs, the
# policy and a Polyak target V only, and its code (Kumar 2019, github.com/vaishak2future/sac,
# adapted from higgsfield's) trains V, a target V and two Qs. stairs_sac is the later SAC
# with a learned temperature and twin target Qs, which the report did not run.
# Report 004 Table I: batch 128, buffer 1e6, lr 3e-4, hidden 256, gamma 0.99, tau 0.01,
# seed 42, 1e6 steps. Two hidden layers of 256: the report's "3 fully connected layers"
# (in, hidden, out), as in that code. That code's value target is min Q - log pi and its Q
# target r + gamma (1 - d) V_target: temperature 1, no reward scale, so alpha 1 and
# reward_scale 1 here. The SAC-V paper scales Ant's reward by 5 (alpha 1/5 in effect):
# algo.reward_scale=5 runs the paper's setting instead (report 000's preset uses 5 too).
defaults:
  - override /algo: sac_v
  - override /env: stairs

algo:
  hidden_sizes: [256, 256]   # Table I: hidden 256; two hidden layers as in the named code
  lr: 3.0e-4                 # Table I (actor, both Qs and V: the code's three lrs)
  gamma: 0.99                # Table I
  tau: 0.01                  # Table I (the code's soft_tau 1e-2)
  alpha: 1.0                 # the code's V target min Q - log pi
  reward_scale: 1.0          # the code uses the reward as it is; the SAC-V paper: 5 for Ant

seed: 42                     # Table I
total_frames: 1000000        # Table I: max steps 1e6
offpolicy:
  init_random_frames: 1000     # not in Table I; the code's random actions for 1000 frames
  buffer_size: 1000000         # Table I
  batch_size: 128              # Table I
eval:
  every: 10000            # as stairs_sac: about every 10 episodes of 1000 frames
  episodes: 10            # as stairs_es (report 004's ES: 10 episodes)
ckpt_every: 50000
