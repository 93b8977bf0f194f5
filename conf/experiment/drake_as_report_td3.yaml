# @package _global_
# Report 002's TD3 on report 002's own task (env drake_reach_as_report: the fixed goal, the
# joint-angle observation, 0.1 rad moves), Table I's settings as its code ran them:
#   python -m sacrl +experiment=drake_as_report_td3 seed=0
# From drake_td3 (Table I): 400-300, lr 1e-3, gamma 0.99, tau 5e-3, batch 100, policy delay
# 2; buffer 1e5 (the code's utils.ReplayBuffer max_size). Random actions for the first 1e4
# frames: the code's start_timesteps = 1e4 (main.py L40 of the TD3 code, branch
# rl_place_cube at 3a481e7, as main.py and TD3.py below; Table I's "timesteps 1e4" matches
# number; the code's max_timesteps is 1e6 and its TD3 runs went to about 900k steps).
# Noises: the report's code adds them in radians to actions of +-0.1 rad (main.py L160,
# TD3.py L102-104), so exploration N(0, 0.1) and target smoothing N(0, 0.2) clipped at 0.5
# are 1.0, 2.0 and 5.0 of sacrl's half action range (drake_td3's 0.1, 0.2 and 0.5 are
# fractions of it: 0.01 rad of exploration here). For drake_td3's fractions instead:
# algo.exploration_noise=0.1 algo.policy_noise=0.2 algo.noise_clip=0.5.
# The report's TD3 runs (branch rl_place_cube, 10 Dec 2018, before rl_sac's env took the
# form drake_reach_as_report follows) also observed the foam brick's position (3 values;
# the brick was placed at reset, from commit 93e67c7 at the goal), had an 8th action (the
# gripper's setpoint, no part of the reward) and gave -999 for a failed simulation, not -50.
# Budget: 5e4 frames, 20 deterministic episodes every 5,000 frames (so the report's 1e4
# is read off too). eval/mean_distance is the report's metric (0.37 m for its TD3).
defaults:
  - drake_td3
  - override /env: drake_reach_as_report
  - _self_

algo:
  exploration_noise: 1.0
  policy_noise: 2.0
  noise_clip: 5.0

env:
  kwargs:
    max_val: 0.1   # drake_td3 sets Table I's 0.2; the code's is 0.1 (environment.py L108)

total_frames: 50000
offpolicy:
  init_random_frames: 10000
eval:
  every: 5000
  episodes: 20
