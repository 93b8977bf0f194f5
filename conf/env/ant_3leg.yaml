# Ant-v5 with legs disabled (report 001): a disabled leg's two motors get gear 0 (no torque),
# the observation is unchanged (105 with contact forces) and the leg is drawn red.
# Legs 1-4 as in ant.xml (joints hip_k/ankle_k), by body name and hip position in the torso
# frame (Ant walks +x): 1 front_left_leg (+x,+y), 2 front_right_leg (-x,+y),
# 3 back_leg (-x,-y), 4 right_back_leg (+x,-y).
name: ant_3leg
id: sacrl/AntLegs-v0
kwargs:
  disabled_legs: [1]  # the legs that become disabled
  include_cfrc_ext_in_observation: true
max_episode_steps: null
# When the legs are disabled: null = from the start; the loop reads it. With frames or
# episodes set (one of them), the env starts with four legs and the loop calls
# set_disabled_legs(kwargs.disabled_legs) in the training env (every worker with
# runtime.env_workers > 1) and the evaluation env once that many training frames / episodes have
# been collected (at the end of that collector batch), with an evaluation right before and
# right after (two rows at the same frame count; the working_legs column tells them apart).
disable_at:
  frames: null
  episodes: null
# Step infos logged per episode (eval/<key>, train/<key>): reduction over the episode's steps.
info_keys:
  working_legs: last
