# Report 002's OWN task (not sacrl's drake_reach, not the hard drake_reach_report presets):
# the 7-DOF arm reaches one fixed goal from a start near the arm (needs 'sacrl[drake]').
# Sources: the report (seeds/002) and its public code, SamirW/6-881-examples branch rl_sac,
# plan_runner/environment.py ("L" = its line; env_utils = plan_runner/env_utils.py there).
#   goal: fixed (0.85, 0, 0.31) m, near the cupboard's mouth: code L102 (the report names
#     no goal). Not observed.
#   observation: the 7 joint positions only: code L195-197 (the report says the end
#     effector's position is not observed). No velocities, no goal.
#   max_val 0.1 rad a step: code L108 (max_action = 0.1, the actor's max_action * tanh);
#     the report's Table I says 0.2. The code is followed. One step is a 0.1 s plan (L121).
#   respect_velocity_limits false: the code does not cap a move (0.1 rad is under every
#     joint's velocity limit x 0.1 s anyway).
#   reward -distance of the gripper body frame (WSG "body", 0.114 m beyond link 7) to the
#     goal: code L199-205 (the report: the block task's "negative squared distance",
#     section III-C; the code, not squared).
#   success_tolerance 0.1: the episode terminates when reward > -0.1, code L133 (the
#     report: "reached within 0.1m of goal position").
#   max_episode_steps 75: code L113 and L136-140 (the report does not say).
#   failure_reward -50: a simulation that fails to integrate ends the episode with reward
#     -50, code L125-129 (the report: a failed sim needs a new simulator).
#   start_low/high: point Q (0.09 m beyond the gripper body, along the fingers) uniform in
#     x 0.05-0.5, y +-0.1, z 0.5, code L151, solved by IK with the gripper pitched 135 deg
#     (45 deg down and forward), env_utils L141-171; undrawable points are redrawn (L150-155).
#     Only x above about 0.40 m is reachable in that pose, so the starts lie there, the
#     end effector 0.48-0.58 m from the goal.
# NOT reproduced: the cupboard (there is NO obstacle: pydrake 1.51 has no
# ManipulationStation and no cupboard model, and sacrl's arm plant has no scene graph or
# contact; more than the hour this variant had), the WSG gripper's mass and geometry, the
# station's arm model and its controller (kp 100, ki 1, kd 20; sacrl: bare iiwa14 URDF,
# inverse dynamics kp 400) and the report's cubic plan per step (sacrl ramps linearly).
# Simulation failures are rare on sacrl's arm, so the -50 is seldom seen.
name: drake_reach_as_report
id: sacrl/DrakeReachAsReport-v0
kwargs:
  max_val: 0.1
  success_tolerance: 0.1
  goal: [0.85, 0.0, 0.31]
  start_low: [0.05, -0.1, 0.5]
  start_high: [0.5, 0.1, 0.5]
  failure_reward: -50.0
  respect_velocity_limits: false
max_episode_steps: 75
# eval/mean_distance: mean over episodes of each episode's mean per-step distance. The
# report's 0.37 m is -return / 75 (-27.83 / 75): the same for an episode that runs its 75
# steps; one that ends at the goal early has -return / 75 below its mean distance (the
# missing steps count 0 m) and one that fails has -50 in its return.
# eval/is_success: the episode ended at the goal; eval/sim_failures: the evaluation env's
# count of failed integrations so far (each one an episode ended with -50).
info_keys:
  is_success: last
  distance: last
  mean_distance: last
  sim_failures: last
