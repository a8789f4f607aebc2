# Issue 36, "combine what helps": the hip-difference term (configs/hip_tracking.yaml, the best return of the gait
# studies, hips in anti-phase but the front leg in front) with the cloning term kept on (the steadiest walkers,
# no falls in 200 episodes, but a shuffle), PPO from a clone of the scripted walker made on this config:
#   decentral clone --config configs/hip_tracking_cloned.yaml --out runs/clone-ht-s0 --iterations 12
#   decentral train --config configs/hip_tracking_cloned.yaml --set run.init_checkpoint=runs/clone-ht-s0/checkpoints/model_0.pt
# (the clone has this config's clock inputs, which the default config's clones lack). One schedule phase in which
# every agent learns, as in configs/cloned_ppo.yaml; the term's decay is moved out of reach (w 1.0 to 0.98 over 2M).
reward:
  imitation: 0.2
  pose: 0.7
  velocity: 0.3
  hip_tracking: 0.5
env:
  reference: alternating
  include_phase_in_state: true
  include_phase_in_obs: true
schedule:
  phases:
    - {start_iteration: 0, learn: [all]}
ppo:
  teacher_coef: 1.0
  teacher_decay_steps: 100000000
run:
  name: hip_tracking_cloned
  best_by: alternating
