# Issue 46's rollout-shape knob on the default run: 4x longer rollouts (16 envs x 512 steps = 8,192 env steps per
# iteration), 10 epochs of 8 mini-batches (1,024 steps each: as many gradient steps per env step as the default's
# 5 x 4 over 2,048), and the schedule and evaluations at the default's env-step marks instead of its iterations.
# Screened by (docs/results/recipe.md):
#   python benchmarks/learning.py --budget 1500000 --seeds 2 --setting rollout=configs/recipe_rollout.yaml ...
ppo:
  num_steps_per_env: 512
  num_learning_epochs: 10
  num_mini_batches: 8
run:
  eval_interval: 12     # every 98,304 env steps (the default: 50 x 2,048 = 102,400)
  save_interval: 6
schedule:
  phases:
    - {start_step: 0, learn: [hip]}
    - {start_step: 40960, learn: [hip, knee]}   # the default's iteration 20
