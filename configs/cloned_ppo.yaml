# Issue 36, item 2: PPO from a behaviour-cloned controller. `decentral clone --config configs/default.yaml --out
# runs/clone` teaches gymnasium's scripted walker's gait to the default controller by DAgger; this config trains it
# on with PPO: pass the clone with `--set run.init_checkpoint=runs/clone/checkpoints/model_0.pt` (its wiring is the
# default's, which this config keeps). One schedule phase in which every agent learns: with the default's
# hips-first phase the knees would play the reference gait's actions instead of their cloned networks for the
# first 20 iterations. Everything else is the default run (docs/guides/cloning.md).
schedule:
  phases:
    - {start_iteration: 0, learn: [all]}
run:
  name: cloned_ppo
