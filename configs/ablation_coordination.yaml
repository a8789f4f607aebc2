# Ablation of the coordination layer: does the connectome's coordination wiring help a decentralised walker?
# Each variant is an overlay of `section.key: value` on the base config (like --set); the coordination
# variants are registered in decentral/controller/coordination_variants.py (the README's ablation section
# says what each keeps and destroys). `decentral ablate --seeds N --budget STEPS --jobs J` override these.
base: default.yaml
budget: 1000000        # env steps per run (489 iterations of 16 envs x 128 steps); the default first reached
                       # a return of 100 at 0.69M and 250 at 1.15M env steps (benchmarks/results/learning.csv)
seeds: 5               # run seed s uses run.seed = brain.seed = s; the same seeds for every variant
threshold: 100.0       # return that counts as reached for "env steps to the threshold"
jobs: 2                # runs trained at once (one core each)
variants:
  full: {}
  no_coordination: {brain.coordination: none}
  rewired: {brain.coordination: rewired}            # coordination pathway rewired, every neuron's degrees kept
  random: {brain.coordination: random}              # coordination pathway random, block edge counts kept
  rewired_all: {brain.coordination: rewired_all}    # every network and edge rewired, degrees kept
  mlp_per_joint: {brain.controller: mlp_per_joint}
  # Internal-only controls (the coordination network's own 79 edges; its 1,109 interface edges stay real).
  # Worth their 10 runs only once `rewired` or `random` differs from `full`: they then say whether the
  # effect lies in the coordination network's own wiring or in its coupling to the legs.
  # rewired_internal: {brain.coordination: rewired_internal}
  # random_internal: {brain.coordination: random_internal}
