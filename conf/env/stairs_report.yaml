# Report 004's own stairs environment, as its code builds it (sacrl/AntStairsReport-v0,
# src/sacrl/envs/stairs_report.py); conf/env/stairs.yaml is sacrl's reworked task.
# Sources: github.com/deveshj48/Learning-to-Walk-Stairs at c52e8a3 (unchanged to 278f55c):
#   C = Code/sac/environment/custom_ant.py, X = Code/sac/custom_ant/ant_stairs.xml
#   (included by Code/sac/custom_ant/scene.xml, the xml_file C:191 loads), R =
#   Code/sac/environment/__init__.py; the ES copies under Code/evolution_strategies are the same.
# Built in code (no XML of theirs copied), the geometry a module constant:
#   no floor (X:23,25 and scene.xml:28 commented out); ten boxes stair0..stair9 in a body at
#   (0, 10, 0) (X:30), box k at local z 0.1 + 0.2 k with half-size (3, 11 - k, 0.1)
#   (X:31-40): a pyramid, steps rising along +y from y = 0 to the top box y in [8, 12]
#   (top z = 2), and down again beyond it; friction 1 0.5 0.5, margin 0.01, condim 3
#   (X:9, the default class), conaffinity 1 (X:31-40); target: a static cube, half 0.5, at
#   (0, 10, 3) (X:44-45), floating 0.5 m above the top box; the torso starts at
#   (0, 0, 0.75) facing +x (X:53, Ant's model unchanged: it is gymnasium's ant.xml line for
#   line), on stair0 at the riser of stair1; RK4, timestep 0.01 (X:3); MuJoCo's default
#   (pyramidal) friction cone, as X sets none.
# Observation 27: qpos without x, y and qvel (C:240, C:402-413; use_contact_forces False).
# Reward (C:344-395): -distance_penalty if the torso's horizontal distance to the cube grew
# (C:356-366), + x velocity of the torso (C:349-353), + healthy_reward on every step, the
# terminating one too (C:254-259: is_healthy or terminate_when_unhealthy), - control cost
# (C:262, C:374); no contact cost (only with use_contact_forces, C:389-392, False at C:193).
# Health (C:279-286): finite state and absolute torso z in [0.2, target z + 2 = 5].
# Frame skip 5 (C:251, dt = 0.05 s), fixed in the env: not an env.kwargs key, as TorchRL's
# GymEnv would take an env.kwargs.frame_skip as its own action repeat.
name: stairs_report
id: sacrl/AntStairsReport-v0
kwargs:
  forward_reward_weight: 1.0     # C:353 forward_reward = x_velocity
  ctrl_cost_weight: 0.5          # C:192
  healthy_reward: 1.0            # C:195
  distance_penalty: 1.0          # C:365-366 rewards -= 1 when the distance grew
  healthy_min_z: 0.2             # C:198 healthy_z_range=(0.2, 4): only its 0.2 is read
  healthy_z_above_target: 2.0    # C:283 max_z = target z (3, X:44) + 2
  terminate_when_unhealthy: true # C:196
  reset_noise_scale: 0.1         # C:201 (uniform on qpos, normal on qvel: C:415-426)
max_episode_steps: null          # the registration's 10000 (R:14)
# Step infos logged per episode (train/<key>, eval/<key> and for max eval/<key>_max):
# stair_step = the highest box stair<k> the torso has been over (0..9; 0 also off the
# stairs), x/y_position = the torso's furthest +x (the reward's direction) and furthest +y
# (up the stairs), z_position = its height at the episode's end (below 0.2: fell off; not
# the max, which the start decides: Ant's ankles start outside their range and snap into it,
# which on the flat floor settles the ant but here strikes the +y feet on stair1 and throws
# the torso 0.5-1.1 m up within 10 steps, in the report's model as in this one),
# distance_to_target = the closest horizontal approach to the cube, torso_spread = RMS
# distance of the torso's (x, y) from their mean (exploration, as conf/env/stairs.yaml).
info_keys:
  stair_step: max
  x_position: max
  y_position: max
  z_position: last
  distance_to_target: min
  torso_spread: last
