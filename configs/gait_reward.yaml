# The default run plus the gait terms of the reward (envs/joint_walker/gait_terms.py, issue 21): every agent pays
# 0.1 per step while its own joint is within 0.05 rad of a joint limit (the limp pins one hip there), and all
# agents earn 0.5 each time the hips pass each other (a limping walker's legs never do). Evaluation returns stay
# BipedalWalker's native return.
reward:
  limit: 0.1
  alternation: 0.5
run:
  name: gait_reward
