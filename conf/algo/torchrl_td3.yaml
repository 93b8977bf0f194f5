# TD3 (Fujimoto et al. 2018) on TorchRL's TD3Loss, run by the generic adapter
# (src/sacrl/algos/torchrl_loss.py): the equations and Algorithm 1's order of algo=td3 (the
# tests check both step by step). TD3Loss has no policy delay: the adapter steps the actor
# term and the targets every policy_delay-th update, after the critics. TD3Loss's noises are
# in action units (algo=td3's are fractions of the half range; the same on [-1, 1] actions).
_target_: sacrl.algos.torchrl_loss.TorchRLLoss
_partial_: true
hidden_sizes: [400, 300]
lr: 1.0e-3
gamma: 0.99
tau: 0.005
policy_delay: 2
delayed: [loss_actor]
exploration: {_target_: sacrl.algos.policies.gaussian_exploration, _partial_: true, sigma: 0.1}
loss:
  _target_: torchrl.objectives.TD3Loss
  _partial_: true
  num_qvalue_nets: 2
  policy_noise: 0.2
  noise_clip: 0.5
  loss_function: l2
networks:
  actor_network:
    _target_: sacrl.algos.policies.bounded_deterministic_actor
    _partial_: true
    max_val: 1.0
  qvalue_network: {_target_: sacrl.algos.torchrl_loss.qvalue, _partial_: true}
