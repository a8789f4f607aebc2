# Fully resolved decentral config: `decentral train --config` this file reproduces the run.
# Schedule: phase 0 at iteration 0 (env step 0), phase 1 at iteration 20 (env step 40,960).
connectome:
  source: synthetic
  synthetic_seed: 0
  synthetic_legs: 2
  min_weight: 5
  k_hops: 2
  leg_neuropils: {0: LegNpT1_L, 1: LegNpT1_R}
  mirror: false
  hip_knee_edges: drop
brain:
  controller: decentral
  coordination: connectome
  bilateral: false
  init: pytorch
  hidden_init: zeros
  activation: tanh
  p_in: 1.0
  motor_last: true
  coloring: largest_first
  dale_signs: {acetylcholine: 1.0, gaba: -1.0, glutamate: -1.0, unknown: 1.0}
  mlp_hidden_dims: [64, 64]
  critic_hidden_dims: [256, 256]
  seed: 1
env:
  num_envs: 16
  workers: 1
  hardcore: false
  max_cycles: 1600
  neighbourhood_k: 1
  lidar: false
  reference: default
  include_phase_in_state: false
  include_phase_in_obs: false
  leg_phase_offset: 0.0
  body:
    length_scale: [1.0, 1.0]
    width_scale: [1.0, 1.0]
    strength_scale: [1.0, 1.0]
    friction_scale: [1.0, 1.0]
    hull_mass_scale: [1.0, 1.0]
    push_impulse: [0.0, 0.0]
    push_step: [100, 400]
    obs_noise: 0.0
    action_delay: 0
reward: {native: 1.0, goal: 0.0, imitation: 0.0, pose: 0.7, velocity: 0.3, limit: 0.0,
  alternation: 0.0, offset: 0.0, stride: 0.0, flight: 0.0, footfall: 0.0, hip_tracking: 0.0}
schedule:
  phases:
  - start_iteration: 0
    start_step: null
    start_fraction: null
    learn: [hip]
    weights: {}
  - start_iteration: 20
    start_step: null
    start_fraction: null
    learn: [hip, knee]
    weights: {}
  frozen_action: reference
ppo: {num_steps_per_env: 128, learning_rate: 0.0003, schedule: fixed, learning_rate_final: 0.0,
  desired_kl: 0.01, num_learning_epochs: 5, num_mini_batches: 4, bptt_chunk_length: 8,
  clip_param: 0.2, clip_schedule: fixed, clip_param_final: 0.0, gamma: 0.99, lam: 0.95,
  value_loss_coef: 1.0, use_clipped_value_loss: true, entropy_coef: 0.0, max_grad_norm: 1.0,
  init_noise_std: 0.5, noise_std_type: scalar, min_noise_std: 0.0, noise_std_schedule: learned,
  noise_std_final: 0.1, return_normalization: true, return_clip: 10.0, train_fall_reward: -100.0,
  obs_normalization: true, symmetry: none, mirror_loss_coef: 1.0, teacher_coef: 0.0,
  teacher_decay_steps: 1000000}
run: {name: default, iterations: 733, seed: 1, save_interval: 25, eval_interval: 50,
  eval_episodes: 20, best_by: return, eval_seed: 1000000, torch_threads: 1, export: true,
  progress: false, init_checkpoint: ''}
