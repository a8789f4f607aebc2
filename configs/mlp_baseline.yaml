# Baseline: rsl_rl's own PPO and MLP actor-critic on the single-agent walker (full 24-dim observation,
# native reward), through the same runner, for comparison with the decentral controller.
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
run:
  name: mlp_baseline
  iterations: 1500
