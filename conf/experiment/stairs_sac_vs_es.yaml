# @package _global_
# Report 004's comparison, SAC against OpenAI-ES on the stairs, is a multirun over two presets
# that share the env and the evaluation:
#   python -m sacrl -m +experiment=stairs_sac_v,stairs_es seed=0,1
# stairs_sac_v is the report's SAC (with a value network; stairs_sac is SAC with a learned
# temperature). Their budgets differ: SAC 1e6 frames (report 004), ES 25.6M frames, at least
# 100 generations (stairs_es); the report plots both against frames, so ES's curve runs on.
# (Hydra cannot sweep a config group from inside one of its own files, and the two algorithms
# take different hyperparameters, so each preset carries its own.) This file alone runs the
# ES side with report 004's settings, i.e. the same as +experiment=stairs_es.
defaults:
  - stairs_es
