# Issue 21: a periodic reward for alternating feet (Siekmann et al., ICRA 2021). Every agent sees a clock, the
# phase of the alternating reference (63 steps, 1.26 s per cycle; `env.include_phase_in_obs`), and all earn
# `reward.footfall` x sin(2 pi phase) x (contact_0 - contact_1) x the forward-speed factor: leg 0 alone on the
# ground in the first half of each cycle, leg 1 alone in the second (envs/joint_walker/gait_terms.py). No
# imitation: the reference only sets the clock. The limit penalty unpins the hips. best.pt is the best evaluation
# whose gait alternates (`run.best_by: alternating`).
reward:
  footfall: 0.5
  limit: 0.1
env:
  reference: alternating
  include_phase_in_state: true
  include_phase_in_obs: true
run:
  name: footfall_clock
  best_by: alternating
