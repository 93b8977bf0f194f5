# @package _global_
# Report 001, experiment 3: leg 1 disabled from the start, no 4-leg training, 625 episodes.
#   python -m sacrl +experiment=ant_3leg_from_start
# Settings as ant_4leg (report 001's hyperparameters).
defaults:
  - ant_4leg
  - _self_

env:
  name: ant_3leg  # what reports call this env setting (the env group is ant_3leg)
  kwargs:
    disabled_legs: [1]
  disable_at:
    frames: null            # null both: disabled from the first frame
    episodes: null

total_frames: 625000        # 625 episodes of at most 1000 frames
