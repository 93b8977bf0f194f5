# SAC with learned temperature (Haarnoja et al. 2018b): all lrs 3e-4, tau 5e-3,
# target entropy -dim(A), twin Q with squared-error loss.
_target_: sacrl.algos.sac.SAC
_partial_: true
hidden_sizes: [256, 256]
lr: 3.0e-4
actor_lr: null       # null = lr
critic_lr: null
alpha_lr: null
gamma: 0.99
tau: 0.005
alpha_init: 1.0
learn_alpha: true    # false: fixed temperature alpha_init
target_entropy: auto # auto = -dim(A)
