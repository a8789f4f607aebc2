# The main run: per-joint BrainRNNs + a coordination BrainRNN on the embedded synthetic MANC-like connectome,
# trained with shared-critic PPO on BipedalWalker's native reward; hips learn first (knees hold the reference
# gait's action), then hips and knees together (from iteration 20), 1,500 iterations of 16 envs x 128 steps.
# Every value of this run is a default of the config dataclasses (decentral/config/schema.py, listed in the docs'
# config table), the one source of defaults; put a deliberate override of the main run here.
{}
