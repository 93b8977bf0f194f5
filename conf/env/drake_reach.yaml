# Report 002's arm reach in pydrake (needs the extra: pip install 'sacrl[drake]').
# Obs 20 (q, v, end effector, goal - end effector), action 7 in [-1, 1], 75 steps an episode.
# max_val: the largest joint move of one 0.1 s step (rad); report 002 Table I uses 0.2.
# success_tolerance: the episode terminates (success) within this distance of the goal (m).
# squared_distance: reward -distance^2 instead of -distance (the report's block-task variant).
# workspace_low/high: the box (m, world frame) where start and goal end-effector positions are
# sampled; report 002 gives no numbers, this one lies in front of the arm well inside reach.
# respect_velocity_limits: cap each joint's move at its velocity limit x 0.1 s (at max_val 0.2
# joints 1, 2, 4 get 0.148, 0.148, 0.131 rad); false = report 002's plain max_val scaling.
# terminate_on_success: false = every episode runs its 75 steps (report 002's metric, the mean
# distance over the episode, needs them). min_goal_distance: goals lie more than this from the
# start (m); null = success_tolerance. This task is easy: a random policy reaches the goal in
# about 24% of episodes (800 seeded episodes); +experiment=drake_reach_report is report
# 002's harder one.
name: drake_reach
id: sacrl/DrakeReach-v0
kwargs:
  max_val: 0.2
  success_tolerance: 0.1
  squared_distance: false
  workspace_low: [0.4, -0.3, 0.2]
  workspace_high: [0.7, 0.3, 0.6]
  respect_velocity_limits: true
  terminate_on_success: true
  min_goal_distance: null
max_episode_steps: 75
# Step infos logged per episode: eval/is_success = success rate, eval/distance = final distance,
# eval/mean_distance = mean over episodes of each episode's mean per-step distance (report
# 002's metric: its TD3 scored 0.37 m, i.e. -27.83 over 75 steps).
info_keys:
  is_success: last
  distance: last
  mean_distance: last
