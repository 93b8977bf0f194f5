# DDPG (Lillicrap et al. 2016, arXiv 1509.02971) on TorchRL's DDPGLoss, run by the generic
# adapter (src/sacrl/algos/torchrl_loss.py); sacrl has no native DDPG. A deterministic tanh
# actor, one critic, target actor and critic by Polyak averaging, Gaussian exploration (the
# paper used Ornstein-Uhlenbeck noise), the "OurDDPG" sizes of the TD3 paper.
_target_: sacrl.algos.torchrl_loss.TorchRLLoss
_partial_: true
hidden_sizes: [256, 256]
lr: 3.0e-4
gamma: 0.99
tau: 0.005
policy_delay: 1
delayed: []
exploration: {_target_: sacrl.algos.policies.gaussian_exploration, _partial_: true, sigma: 0.1}
loss:
  _target_: torchrl.objectives.DDPGLoss
  _partial_: true
  loss_function: l2
  delay_actor: true
  delay_value: true
networks:
  actor_network:
    _target_: sacrl.algos.policies.bounded_deterministic_actor
    _partial_: true
    max_val: 1.0
  value_network: {_target_: sacrl.algos.torchrl_loss.qvalue, _partial_: true}   # Q(s, a)
