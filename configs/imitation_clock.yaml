# Issue 21, "an imitation term of an alternating reference ... with the gait phase in the observation": the
# imitation run of configs/imitation_alternating.yaml (w_I 0.2 against the shipped alternating reference, hips in
# anti-phase), with the reference phase (sin, cos) in every agent's observation as well as in the critic's state.
# Without it the decentral actors cannot know where in the reference cycle they are (the phase was in the critic's
# state only), so the imitation term paid about as much for standing as for walking out of time. best.pt is the
# best evaluation whose gait alternates (`run.best_by: alternating`).
reward:
  imitation: 0.2
  pose: 0.7
  velocity: 0.3
env:
  reference: alternating
  include_phase_in_state: true
  include_phase_in_obs: true
run:
  name: imitation_clock
  best_by: alternating
