# @package _global_
# Report 004's comparison, SAC against OpenAI-ES on the stairs, is a multirun over two presets
# that share the env, the evaluation and the 1e6-frame budget:
#   python -m sacrl -m +experiment=stairs_sac,stairs_es seed=0,1
# (Hydra cannot sweep a config group from inside one of its own files, and the two algorithms
# take different hyperparameters, so each preset carries its own.) This file alone runs the
# ES side with report 004's settings, i.e. the same as +experiment=stairs_es.
defaults:
  - stairs_es
