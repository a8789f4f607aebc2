# The walker on REAL fly wiring: the MANC v1.0 "standard leg" excerpt of the left front leg (T1 L, 143
# neurons, ../shared/connectome/manc_t1l_standard_leg; third-party data, read in place, never copied).
# The excerpt has one leg, so both walker legs map to LegNpT1_L and leg 1 gets a mirrored copy of leg 0's
# hip and knee networks (`mirror: true`, which assumes bilateral symmetry); the coordination network is the
# excerpt's 12 inter-leg neurons, wired to both copies by the same interface edges. Give another MANC or
# neuPrint export with `--set connectome.source=PATH` (a relative path is read from the current directory).
# Everything else is the default config (configs/default.yaml).
connectome:
  source: ../shared/connectome/manc_t1l_standard_leg
  min_weight: 5
  k_hops: 2
  leg_neuropils: {0: LegNpT1_L, 1: LegNpT1_L}
  mirror: true
  hip_knee_edges: drop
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
  name: real_excerpt
  iterations: 1500
  save_interval: 25
