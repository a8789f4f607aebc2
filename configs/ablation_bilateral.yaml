# The coordination question on a symmetric controller (issue 21, item 4): the bilateral controller
# (configs/bilateral.yaml: one hip and one knee network shared by both legs), the same without its coordination
# network, and per-joint MLPs on the same mirrored wiring; the same seeds for every variant, compared on the
# return and the gait measures. Run:  decentral ablate --config configs/ablation_bilateral.yaml
base: bilateral.yaml
budget: 2000000
seeds: 5
threshold: 100.0
jobs: 2
variants:
  full: {}
  no_coordination: {brain.coordination: none}
  mlp_per_joint: {brain.controller: mlp_per_joint, brain.bilateral: false}
