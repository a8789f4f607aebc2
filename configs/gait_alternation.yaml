# Issue 21: the default run with three gait terms of the reward (envs/joint_walker/gait_terms.py): every agent
# pays 0.1 per step while its own joint is within 0.05 rad of a joint limit, all agents earn 2.0 each time the hips
# pass each other, and all pay 0.3 x the hips' running offset (|moving average of hip_0 - hip_1| over ~1 s, rad)
# per step, which a walk whose front leg stays in front pays at every step. best.pt is the best evaluation whose
# gait alternates (`run.best_by: alternating`), so that a limp with a higher return does not take its place.
# Evaluation returns stay BipedalWalker's native return.
reward:
  limit: 0.1
  alternation: 2.0
  offset: 0.3
run:
  name: gait_alternation
  best_by: alternating
