# Where and how a run is placed on the machine; none of it changes what is learned, except
# env_workers (a resume then starts new episodes) and device (other kernels, other numbers).
device: cpu            # cpu | cuda | cuda:N | mps
threads: null          # torch threads for this run; null = the cores idle when it starts
env_workers: 1         # training env copies: 1 = in this process; N > 1 = a TorchRL ParallelEnv
                       # of N worker processes (offpolicy.frames_per_batch % N == 0)
seeds_per_process: 1   # K > 1: seeds seed..seed+K-1 trained in this one process (sac, td3, sac_v),
                       # one stacked update for all; each seed writes its own run folder
                       # seed<s>/ inside this run's folder, as a lone run would
eval_helper: auto      # a second process steps half of each evaluation's episodes (the same
                       # numbers): auto = with 2+ threads and evaluations of 2000+ env steps
                       # (Ant and the stairs, not Reacher) | true | false
