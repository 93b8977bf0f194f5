# @package _global_
# Report 002's budget and schedule, shared by its TD3 (drake_td3, drake_reach_report) and SAC
# (drake_reach_report_sac): 1e4 timesteps, batch 100, buffer 1e5 (the report's code), a
# warm-up of 1,000 random frames (the report's code took its whole budget: its actor never
# trained), 20 evaluation episodes every 2,000 frames.
total_frames: 10000
offpolicy:
  init_random_frames: 1000
  batch_size: 100
  buffer_size: 100000
eval:
  every: 2000
  episodes: 20
