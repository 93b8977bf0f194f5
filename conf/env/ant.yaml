# Ant-v5 (obs 105 with contact forces, action 8 in [-1, 1], 1000 steps an episode).
name: ant
id: Ant-v5
kwargs: {}
max_episode_steps: null
