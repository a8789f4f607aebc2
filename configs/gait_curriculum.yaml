# Issue 21: configs/gait_alternation.yaml's gait terms (limit 0.1, crossing 2.0, offset 0.3) as a curriculum: the
# walker first learns to walk under a light offset penalty, then from 800,000 env steps on pays the hips' running
# offset at 1.0 per rad per step, to move a front leg that stays in front back to the other's mean. Trained from
# the start with offset 1.0 the walker scissors its legs in place for the crossing bonus and does not learn to
# walk in 1.5M env steps (docs/results/gait.md). best.pt is the best evaluation whose gait alternates.
reward:
  limit: 0.1
  alternation: 2.0
  offset: 0.3
schedule:
  phases:
    - {start_iteration: 0, learn: [hip]}
    - {start_iteration: 20, learn: [hip, knee]}
    - {start_step: 800000, learn: [hip, knee], weights: {all: {offset: 1.0}}}
run:
  name: gait_curriculum
  best_by: alternating
