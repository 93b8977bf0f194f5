# @package _global_
# Report 002's SAC on its hard task, with TD3's budget and schedule:
#   python -m sacrl +experiment=drake_reach_report_sac
# Report 002's SAC diverged with fixed temperatures of 0.01-0.2. Here the temperature is
# learned from 0.05: SAC's usual start of 1.0 outweighs this task's rewards (about -0.5 a
# step) and the arm explored at random for the whole budget (studies/drake_reach_report/drake_reach.md:
# 12% success). Networks, lr, gamma and tau are TD3's (drake_td3).
defaults:
  - drake_report_schedule
  - drake_reach_hard
  - override /algo: sac
  - _self_

algo:
  hidden_sizes: [400, 300]
  lr: 1.0e-3
  gamma: 0.99
  tau: 0.005
  alpha_init: 0.05
