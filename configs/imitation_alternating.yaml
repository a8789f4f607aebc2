# Imitating an alternating gait (issue 21, "an imitation term of an alternating reference added to the native
# reward"): the default run, plus every joint agent's imitation reward (report eq. 1: w_I * (w_P r_P + w_V r_V) of
# its own joint) against the shipped alternating reference (`env.reference: alternating`, hips in anti-phase,
# recorded from the bilateral + gait-terms walker that alternates; envs/joint_walker/data/README.md), and the
# reference's phase in the critic's state. The native reward stays at 1. NOT TRAINED YET: its weights are a first
# guess (w_I 0.2: an imitation reward of at most 0.2 per step beside a native one of ~0.2 per step of a walker).
reward:
  imitation: 0.2
  pose: 0.7
  velocity: 0.3
env:
  reference: alternating
  include_phase_in_state: true
run:
  name: imitation_alternating
