# Issue 21: a bilateral-symmetric controller. Both walker legs are wired from one leg neuropil (its mirrored copy
# for leg 1), and leg 1's hip and knee slots share leg 0's networks, normalisers and interface-edge weights
# (`brain.bilateral`): one hip and one knee network drive both legs, each leg from its own observation and state,
# so the controller is exactly leg-swap symmetric. Everything else is the default run.
connectome:
  leg_neuropils: {0: LegNpT1_L, 1: LegNpT1_L}
  mirror: true
brain:
  bilateral: true
run:
  name: bilateral
