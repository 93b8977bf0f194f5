# SAC with a value network (Haarnoja et al. 2018, arXiv 1801.01290), the paper as written:
# twin Q on the full batch against r_s r + gamma (1 - d) V_target(s'), V against
# min_i Q_i - alpha log pi, Polyak target V only. Paper: all lrs 3e-4, tau 0.005,
# gamma 0.99, 256-256 ReLU, no temperature (alpha 1) and a reward scale (5 for Ant).
_target_: sacrl.algos.sac_v.SACV
_partial_: true
hidden_sizes: [256, 256]
lr: 3.0e-4
actor_lr: null       # null = lr
critic_lr: null
value_lr: null
gamma: 0.99
tau: 0.005
alpha: 1.0           # fixed temperature
reward_scale: 1.0    # rewards x this inside the loss; r_s at alpha 1 ~ alpha 1/r_s
actor_q: min         # min | q1: the Q in J_pi (min of both, or Q1 alone)
