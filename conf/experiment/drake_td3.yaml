# @package _global_
# Report 002: TD3 on the Drake arm reach, Table I settings. Run: python -m sacrl +experiment=drake_td3
# Table I: max_val 0.2 rad (env.kwargs.max_val; the actor spans [-1, 1] and the env scales),
# 1e4 timesteps, exploration noise 0.1, policy noise 0.2, batch 100, gamma 0.99, tau 5e-3,
# lr 1e-3; the report's public code: noise clip 0.5, policy delay 2, 400-300, buffer 1e5.
# Budget and schedule: drake_report_schedule.
defaults:
  - drake_report_schedule
  - override /algo: td3
  - override /env: drake_reach
  - _self_

algo:
  hidden_sizes: [400, 300]
  lr: 1.0e-3
  gamma: 0.99
  tau: 0.005
  exploration_noise: 0.1
  policy_noise: 0.2
  noise_clip: 0.5
  policy_delay: 2

env:
  kwargs:
    max_val: 0.2
