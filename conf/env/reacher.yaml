# Reacher-v5 (obs 10, action 2, 50 steps an episode), reward -distance - |a|^2.
# tolerance: report 000's terminal state (fingertip within tolerance of the target); null = off.
name: reacher
id: sacrl/Reacher-v0
kwargs:
  tolerance: null
max_episode_steps: null
