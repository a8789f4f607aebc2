# The coordination question on REAL wiring with legs blind to each other (issue 35, item 3): the MANC excerpt
# (configs/real_excerpt.yaml: its 12 inter-leg neurons are the coordination network) at `env.neighbourhood_k: 0`.
# Do the fly's own inter-leg neurons, wired as in MANC, coordinate better than none, or than a rewiring of them
# that keeps every neuron's degrees? The same seeds for every variant. The excerpt is third-party data read in
# place from ../shared (run from the repository root). Run:
#   decentral ablate --config configs/ablation_local_real.yaml --out runs/coordination_local_real \
#       --keep-runs benchmarks/results/coordination_local_real/runs
base: real_excerpt.yaml
budget: 1500000        # env steps per run (733 iterations of 16 envs x 128 steps)
seeds: 5
threshold: 100.0
jobs: 1
variants:
  full: {env.neighbourhood_k: 0}
  no_coordination: {env.neighbourhood_k: 0, brain.coordination: none}
  rewired: {env.neighbourhood_k: 0, brain.coordination: rewired}   # the 12 neurons' edges rewired, degrees kept
