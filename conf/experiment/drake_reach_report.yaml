# @package _global_
# Report 002 as hard as the report's task: TD3 with its Table I settings (drake_td3) on a goal
# distribution a random policy rarely solves, episodes of 75 steps that go on after the goal
# is reached, and the report's metric logged:
#   python -m sacrl +experiment=drake_reach_report
# Report 002 gives no goal distribution; its TD3 "moves the end effector toward the goal and
# stops a constant distance away", 0.37 m on average, so its goals lay well away from the
# start. Here start and goal lie in a box wider across the arm (0.3-0.6 m ahead, +-0.6 m
# across, 0.15-0.7 m high; IK solved every start of 1600 episodes) and more than 0.9 m apart. Uniform
# random actions for 75 steps came within 0.1 m of the goal in 2.5% of 600 seeded episodes,
# 1.6% of 1000 and 1.5% of 200 others (the default drake_reach task: 24% of 800, 19% of
# 200: tests/envs/test_drake_reach.py measures both on 200, marked slow); minimum distances of
# 0.4-0.55 m in the default box still gave 8-12% (400 episodes each): a random arm sweeps
# its base joint widely, so far goals need the wider box.
# Metrics: eval/mean_distance = the mean per-step distance of an episode (report 002's 0.37 m;
# uniform random actions score about 0.95 m here), eval/is_success = reached within 0.1 m at
# some step, eval/distance = the final distance.
defaults:
  - drake_td3
  - drake_reach_hard
  - _self_
