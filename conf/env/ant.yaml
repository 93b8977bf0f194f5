# Ant-v5 (obs 105 with contact forces, action 8 in [-1, 1], 1000 steps an episode).
# sacrl/AntLegs-v0 with every leg working is Ant-v5 with a leaner step: the same simulation,
# observation, reward and termination, tested bit for bit against gymnasium's AntEnv.
name: ant
id: sacrl/AntLegs-v0
kwargs: {}
max_episode_steps: null
