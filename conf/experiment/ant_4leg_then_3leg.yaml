# @package _global_
# Report 001, experiment 2: 4 legs for 700 episodes, then leg 1 disabled and training goes
# on (same networks, optimiser and replay buffer) to 1350 episodes, for comparison with
# experiment 1 (ant_4leg). An evaluation runs right before and right after the switch.
#   python -m sacrl +experiment=ant_4leg_then_3leg
# The variant in two runs, with a fresh replay buffer for the second: +experiment=ant_4leg,
# then +experiment=ant_3leg_from_start init_from=<the first run's folder>.
defaults:
  - ant_4leg
  - _self_

env:
  name: ant_4leg_then_3leg  # what reports call this env setting (the env group is ant_3leg)
  kwargs:
    disabled_legs: [1]
  disable_at:
    episodes: 700           # counted over training episodes (evaluation ones do not count)
