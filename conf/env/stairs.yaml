# Ant on ten stairs with a target block at the top (report 004), floor removed.
# obs 30 = Ant's 27 (no contact forces) + target minus torso position (world frame); action 8.
# Reward: healthy + progress toward the target (horizontal, per second) - control cost
# - distance_penalty whenever the distance to the target grew (report 004's -1).
name: stairs
id: sacrl/AntStairs-v0
kwargs:
  n_steps: 10
  rise: 0.2            # m per step
  tread: 1.0           # m per step
  stair_width: 6.0     # m
  start_distance: 1.0  # m from the ant's start to the first riser
  top_length: 4.0      # m, depth of the top step that holds the target
  landing_length: 2.0  # m of landing behind the start (only without the floor)
  target_size: 1.0     # m, edge of the target cube resting on the top step
  keep_floor: false
  forward_reward_weight: 1.0   # weight of the progress toward the target
  distance_penalty: 1.0        # paid whenever the distance to the target grew
  healthy_reward: 1.0
  ctrl_cost_weight: 0.5
  contact_cost_weight: 0.0
  healthy_z_range: [0.2, 1.0]  # torso height above the surface under it
  reach_threshold: 0.75        # m from the torso centre to the target cube
  terminate_at_target: false
  terminate_when_unhealthy: true
  include_cfrc_ext_in_observation: false
  reset_noise_scale: 0.1
max_episode_steps: null
# Step infos logged per episode: eval/stair_step = mean highest step reached (and
# eval/stair_step_max the best episode), eval/reached_target = success rate,
# eval/torso_spread = mean over episodes of the spread of each episode's torso (x, y)
# positions (RMS distance from their mean, m): how widely the ant explored (report 004).
info_keys:
  stair_step: max
  reached_target: max
  torso_spread: last
