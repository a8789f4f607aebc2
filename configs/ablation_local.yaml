# The coordination question where coordination is the only channel (issue 35): the coordination ablation on
# legs that cannot see each other (configs/local.yaml, `env.neighbourhood_k: 0`), against the full controller
# at the default k = 1 trained with the same code. The same seeds for every variant. Run:
#   decentral ablate --config configs/ablation_local.yaml --jobs 1 --keep-runs benchmarks/results/coordination_local/runs
base: local.yaml
budget: 1500000        # env steps per run (733 iterations of 16 envs x 128 steps)
seeds: 5
threshold: 100.0
jobs: 1
variants:
  full: {}
  no_coordination: {brain.coordination: none}
  rewired: {brain.coordination: rewired}            # coordination pathway rewired, every neuron's degrees kept
  mlp_per_joint: {brain.controller: mlp_per_joint}
  full_k1: {env.neighbourhood_k: 1}                 # the default: each hip sees the other hip
