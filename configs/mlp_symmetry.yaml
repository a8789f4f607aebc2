# Issue 21: the MLP baseline with leg-swap data augmentation (rsl_rl's Symmetry extension, `ppo.symmetry`): every
# mini-batch also holds its mirrored copy (legs exchanged in the observation and the action). Otherwise the baseline.
brain:
  controller: mlp
  mlp_hidden_dims: [64, 64]
env:
  num_envs: 16
reward:
  native: 1.0
schedule:
  phases:
    - {start_iteration: 0, learn: [all]}
ppo:
  num_steps_per_env: 128
  learning_rate: 3.0e-4
  schedule: fixed
  num_learning_epochs: 5
  num_mini_batches: 4
  init_noise_std: 0.5
  symmetry: augmentation
run:
  name: mlp_symmetry
  iterations: 1500
