# The coordination question on the gait (issue 21, item 4): the gait-alternation run (configs/gait_alternation.yaml:
# the default controller with the limit, crossing and offset terms), the same without its coordination
# network, and per-joint MLPs; the same seeds for every variant, compared on the return and the gait measures
# (`benchmarks/learning.py --runs ...` evaluates best.pt on fresh seeds). Run:
#   decentral ablate --config configs/ablation_gait.yaml
base: gait_alternation.yaml
budget: 2000000
seeds: 5
threshold: 250.0
jobs: 2
variants:
  full: {}
  no_coordination: {brain.coordination: none}
  mlp_per_joint: {brain.controller: mlp_per_joint}
