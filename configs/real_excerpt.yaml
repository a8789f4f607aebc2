# The main run (configs/default.yaml, i.e. the config dataclass defaults) on REAL fly wiring: the MANC v1.0
# "standard leg" excerpt of the left front leg (T1 L, 143 neurons, ../shared/connectome/manc_t1l_standard_leg;
# third-party data, read in place, never copied). The excerpt has one leg, so both walker legs map to
# LegNpT1_L and leg 1 gets a mirrored copy of leg 0's hip and knee networks (`mirror: true`, which assumes
# bilateral symmetry); the coordination network is the excerpt's 12 inter-leg neurons, wired to both copies by
# the same interface edges. Give another MANC or neuPrint export with `--set connectome.source=PATH` (a
# relative path is read from the current directory, so run from the repository root).
connectome:
  source: ../shared/connectome/manc_t1l_standard_leg
  leg_neuropils: {0: LegNpT1_L, 1: LegNpT1_L}
  mirror: true
run:
  name: real_excerpt
