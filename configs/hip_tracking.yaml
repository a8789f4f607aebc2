# Issue 36, item 3: the imitation of the alternating reference with a clock in every actor's observation
# (configs/imitation_clock.yaml), plus the hip-tracking gait term: a shared reward for following the reference's
# hip_0 - hip_1 with a 0.15 rad kernel, where eq. 1's flat pose term tolerated a front leg 0.5-1.1 rad ahead.
reward:
  imitation: 0.2
  pose: 0.7
  velocity: 0.3
  hip_tracking: 0.5
env:
  reference: alternating
  include_phase_in_state: true
  include_phase_in_obs: true
run:
  name: hip_tracking
  best_by: alternating
