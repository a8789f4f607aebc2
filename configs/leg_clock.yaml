# Issue 36, item 1: a clock per leg, half a cycle apart, on the bilateral controller. One hip and one knee network
# drive both legs (configs/bilateral.yaml), every agent sees the reference phase (configs/imitation_clock.yaml), and
# leg 1's agents see it shifted by half a cycle (`env.leg_phase_offset: 0.5`): leg 1 then runs leg 0's program
# half a cycle later, so the legs alternate by construction once the policy uses its clock. The imitation term of
# the alternating reference gives the clock a meaning; best.pt is the best evaluation whose gait alternates.
connectome:
  leg_neuropils: {0: LegNpT1_L, 1: LegNpT1_L}
  mirror: true
brain:
  bilateral: true
reward:
  imitation: 0.2
  pose: 0.7
  velocity: 0.3
env:
  reference: alternating
  include_phase_in_state: true
  include_phase_in_obs: true
  leg_phase_offset: 0.5
run:
  name: leg_clock
  best_by: alternating
