# Does a controller built from the bigger selections learn at all (issue 25)? configs/large_selection.yaml (each
# joint's BrainRNN from every local interneuron within 3 hops of its motor pool, on the synthetic tables at the
# full MANC's size) beside the default, 2 seeds x 1M env steps. Generate the tables first (~30 s, runs/ is
# git-ignored):  decentral connectome synth --scale 1 --out runs/synthetic_manc_full
# then:          decentral ablate --config configs/ablation_large_selection.yaml
base: large_selection.yaml
budget: 1000000
seeds: 2
threshold: 100.0
jobs: 2
variants:
  large_selection: {}
