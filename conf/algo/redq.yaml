# REDQ (Chen et al. 2021, arXiv 2101.05982) on TorchRL's REDQLoss, run by the generic adapter
# (src/sacrl/algos/torchrl_loss.py); sacrl has no native REDQ. An ensemble of 10 Q networks,
# the target from the min over a random subset of 2, SAC's learned temperature. The paper's
# update-to-data ratio is 20: set offpolicy.utd_ratio=20 to match it.
_target_: sacrl.algos.torchrl_loss.TorchRLLoss
_partial_: true
hidden_sizes: [256, 256]
lr: 3.0e-4
gamma: 0.99
tau: 0.005
policy_delay: 1
delayed: []
exploration: null
loss:
  _target_: torchrl.objectives.REDQLoss
  _partial_: true
  num_qvalue_nets: 10
  sub_sample_len: 2
  loss_function: l2
  alpha_init: 1.0
  min_alpha: 1.0e-4  # TorchRL's default floor (0.1) stops the temperature well above SAC's
  max_alpha: 10.0
  fixed_alpha: false
  target_entropy: auto
networks:
  actor_network: {_target_: sacrl.algos.policies.tanh_gaussian_actor, _partial_: true}
  qvalue_network: {_target_: sacrl.algos.torchrl_loss.qvalue, _partial_: true}
