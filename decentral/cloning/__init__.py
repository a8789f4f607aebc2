"""Behaviour cloning with DAgger: teach gymnasium's scripted walker's gait to a controller before PPO.

One concept per module:

- `teacher`: the teacher, gymnasium's `BipedalWalkerHeuristics` (the `procedural` reference), one state machine
  per environment, stepped on the states the walker actually visits;
- `dataset`: rollouts of the student (or, with probability beta, the teacher) in the real batched environment,
  every visited state labelled with the teacher's action, cut into episodes and aggregated;
- `fit`: the action-mean regression (truncated backpropagation through the recurrent state) and the action error;
- `dagger`: the loop (collect, aggregate, fit, decay beta) and the checkpoint it writes;
- `warm_start`: `run.init_checkpoint`, PPO started from a cloned (or any) checkpoint's actor weights;
- `teacher_term`: the cloning term PPO keeps while it trains on (`ppo.teacher_coef`, decaying), and the error
  both fits use.
"""
