# @package _global_
# Report 002's hard task (drake_reach_report and drake_reach_report_sac; see
# drake_reach_report.yaml for how it was chosen): start and goal in a box wider across the
# arm and more than 0.9 m apart, every episode its 75 steps, the report's metric logged.
defaults:
  - override /env: drake_reach

env:
  name: drake_reach_hard  # what reports call this env setting (the env group is drake_reach)
  kwargs:
    terminate_on_success: false
    workspace_low: [0.3, -0.6, 0.15]
    workspace_high: [0.6, 0.6, 0.7]
    min_goal_distance: 0.9
  info_keys:
    is_success: max
    distance: last
    mean_distance: last
