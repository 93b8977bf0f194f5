# SAC (Haarnoja et al. 2018b) on TorchRL's SACLoss, run by the generic adapter
# (src/sacrl/algos/torchrl_loss.py): the equations of algo=sac, which the tests check against
# the paper and against this step by step. Squared-error critic loss, as in the paper (SACLoss
# defaults to smooth-L1); target entropy auto = -dim(A).
_target_: sacrl.algos.torchrl_loss.TorchRLLoss
_partial_: true
hidden_sizes: [256, 256]
lr: 3.0e-4
gamma: 0.99
tau: 0.005
policy_delay: 1
delayed: []          # loss terms that step only every policy_delay-th update
exploration: null    # the stochastic actor explores by sampling
loss:
  _target_: torchrl.objectives.SACLoss
  _partial_: true
  num_qvalue_nets: 2
  loss_function: l2
  alpha_init: 1.0
  fixed_alpha: false
  target_entropy: auto
networks:            # the loss's network arguments, each built on the env's shapes
  actor_network: {_target_: sacrl.algos.policies.tanh_gaussian_actor, _partial_: true}
  qvalue_network: {_target_: sacrl.algos.torchrl_loss.qvalue, _partial_: true}
