# SAC-V (Haarnoja et al. 2018) on our own TorchRL LossModule (src/sacrl/algos/sac_v_loss.py),
# run by the generic adapter: the paper's equations, as algo=sac_v (the tests check both
# against the paper and each other step by step).
_target_: sacrl.algos.torchrl_loss.TorchRLLoss
_partial_: true
hidden_sizes: [256, 256]
lr: 3.0e-4
gamma: 0.99
tau: 0.005           # the target V's (the only target network)
policy_delay: 1
delayed: []
exploration: null
loss:
  _target_: sacrl.algos.sac_v_loss.SACVLoss
  _partial_: true
  num_qvalue_nets: 2
  alpha: 1.0         # fixed temperature
  reward_scale: 1.0  # rewards x this inside the loss
  actor_q: min       # min | q1: the Q in J_pi
networks:
  actor_network: {_target_: sacrl.algos.policies.tanh_gaussian_actor, _partial_: true}
  qvalue_network: {_target_: sacrl.algos.torchrl_loss.qvalue, _partial_: true}
  value_network: {_target_: sacrl.algos.torchrl_loss.state_value, _partial_: true}
