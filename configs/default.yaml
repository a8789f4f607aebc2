# Default run: per-joint BrainRNNs + a coordination BrainRNN on the embedded synthetic MANC-like
# connectome, trained with shared-critic PPO on BipedalWalker's native reward. Hips learn first
# (knees hold the reference gait's action), then hips and knees together.
connectome:
  source: synthetic
  synthetic_seed: 0
  min_weight: 5
  k_hops: 2
  leg_neuropils: {0: LegNpT1_L, 1: LegNpT1_R}
brain:
  controller: decentral
  coordination: connectome
  init: pytorch
  hidden_init: zeros
  activation: tanh
  p_in: 1.0
env:
  num_envs: 16
  neighbourhood_k: 1
reward:
  native: 1.0
  goal: 0.0
  imitation: 0.0
schedule:
  frozen_action: reference
  phases:
    - {start_iteration: 0, learn: [hip]}
    - {start_iteration: 20, learn: [hip, knee]}
ppo:
  num_steps_per_env: 128
  learning_rate: 3.0e-4
  schedule: fixed
  num_learning_epochs: 5
  num_mini_batches: 4
  gamma: 0.99
  lam: 0.95
  entropy_coef: 0.0
  init_noise_std: 0.5
run:
  name: default
  iterations: 1500
  save_interval: 25
