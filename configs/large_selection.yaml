# Bigger joint networks: each joint's BrainRNN is every local interneuron of its leg neuropil with a path of
# >= 10-synapse edges to the joint's motor pool (up to 3 hops), on the SYNTHETIC connectome at the size of the
# full MANC (23,460 neurons, ~3.2M connections; decentral/connectome/synthetic_scaled.py). Generate the tables
# once (deterministic, ~30 s, ~200 MB; runs/ is git-ignored), from the repository root:
#     decentral connectome synth --scale 1 --out runs/synthetic_manc_full
# This selects ~1,110 neurons per walker leg (hip ~370, knee ~740; coordination 540 inter-leg neurons, ~16,000
# interface edges) against 234 in the whole default union. Everything else is the default run's.
connectome:
  source: runs/synthetic_manc_full
  min_weight: 10
  k_hops: 3
run:
  name: large_selection
