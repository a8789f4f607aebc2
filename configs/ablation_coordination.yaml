# Ablation of the coordination layer. Each variant is an overlay of `section.key: value` on the base
# config (like --set). `decentral ablate --seeds N --budget STEPS` overrides seeds and budget.
base: default.yaml
budget: 300000
seeds: 3
threshold: 0.0
jobs: 1
variants:
  full: {}
  no_coordination: {brain.coordination: none}
  rewired: {brain.coordination: rewired}
  random: {brain.coordination: random}
  mlp_per_joint: {brain.controller: mlp_per_joint}
