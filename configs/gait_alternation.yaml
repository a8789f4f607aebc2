# Issue 21: the default run with the gait terms of the reward, the crossing bonus 4x configs/gait_reward.yaml's:
# every agent pays 0.1 per step while its own joint is within 0.05 rad of a joint limit, and all agents earn 2.0
# each time the hips pass each other (envs/joint_walker/gait_terms.py). best.pt is the best evaluation whose gait
# alternates (`run.best_by: alternating`), so that a limp with a higher return does not take its place.
# Evaluation returns stay BipedalWalker's native return.
reward:
  limit: 0.1
  alternation: 2.0
run:
  name: gait_alternation
  best_by: alternating
