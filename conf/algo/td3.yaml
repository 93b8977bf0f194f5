# TD3 (Fujimoto et al. 2018, arXiv 1802.09477) with the paper's defaults: 400-300 ReLU,
# Adam lr 1e-3, tau 0.005, gamma 0.99, target smoothing N(0, 0.2) clipped at 0.5, actor and
# targets every 2 critic steps, exploration N(0, 0.1). Noises are fractions of the half
# action range. (The authors' repo now uses 256-256 and lr 3e-4.)
_target_: sacrl.algos.td3.TD3
_partial_: true
hidden_sizes: [400, 300]
lr: 1.0e-3
actor_lr: null       # null = lr
critic_lr: null
gamma: 0.99
tau: 0.005
policy_noise: 0.2    # target policy smoothing (Eq. 14)
noise_clip: 0.5
policy_delay: 2      # actor and target updates every this many critic updates
exploration_noise: 0.1
max_val: 1.0         # actor = max_val * tanh(x) on the action bounds; 1 spans them
