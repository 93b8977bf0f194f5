# OpenAI-ES (Salimans et al. 2017, arXiv 1703.03864), run by its own loop (src/sacrl/loops/evolution/):
#   python -m sacrl algo=es env=reacher
# The method as in the paper: mirrored noise, centred-rank fitness shaping, weight decay,
# Adam on the gradient estimate, observation normalisation, fixed sigma. The paper's starter
# settings: sigma 0.02, Adam step 0.01, L2 0.005, 256-256 tanh. Report 004 used population
# 256, sigma 0.1, 40-40 (ReLU hidden, tanh output), lr 0.06, z-score fitness, no mirroring,
# sigma x0.99 every 20 generations: +experiment=stairs_sac_vs_es sets those.
# Budget: the top-level total_frames (env frames of the population's rollouts); eval.* (the
# mean policy is evaluated after the generation that crosses a multiple of eval.every frames)
# and ckpt_every are shared with the off-policy loop; its offpolicy.* keys do not apply.
_target_: sacrl.algos.es.make_es
_partial_: true
loop: evolution          # run.train hands algo=es to the population loop
seed: ${seed}
population: 256          # members per generation (even with mirrored noise)
hidden_sizes: [40, 40]   # report 004's size (the paper: 256-256)
activation: tanh         # hidden activation: tanh (paper) | relu (report 004); output is tanh
                         # scaled to the action bounds
sigma: 0.02              # noise std of the parameter perturbations
sigma_decay: 1.0         # sigma *= sigma_decay every sigma_decay_every generations (1 = fixed)
sigma_decay_every: 1
sigma_min: 0.0
mirrored: true           # antithetic pairs +eps, -eps
fitness: centred_rank    # centred_rank (paper) | zscore (report 004) | raw
optimizer: adam          # adam | sgd (plain ascent, optional momentum)
lr: 0.01
momentum: 0.0            # sgd only
weight_decay: 0.005      # L2 coefficient: the estimate gets - weight_decay * theta
obs_norm: true           # normalise observations by running rollout statistics
backend: local           # local: worker processes on this machine | ray: Ray actors
workers: null            # worker processes / Ray actors; null = one per core (<= population)
lockstep_members: 64     # members a worker steps together (one batched forward); null = its whole slice.
                         # 64: Reacher measured faster than whole slices of 128-256 (perhaps
                         # the batch's MuJoCo data stays in cache), Ant the same
ray_address: null        # backend=ray: null = start a local Ray; "auto" or host:port = a cluster
