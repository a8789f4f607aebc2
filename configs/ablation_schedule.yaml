# Ablation of per-joint reward schedules on the report's reward (configs/report_reward.yaml: imitation of the
# shipped reference gait + goal reward, w_I 0.8 / w_G 0.2, no native reward): does training the hips before the
# knees (or the reverse, or rewarding them for different things first) change what is learned?
# Each variant replaces `schedule.phases` (an overlay like --set). Phases start at a fraction of the budget, so
# a schedule keeps its meaning under `--budget` or another env.num_envs / ppo.num_steps_per_env. A frozen agent
# holds the reference gait's action at the current phase (schedule.frozen_action: reference).
# `decentral ablate --config configs/ablation_schedule.yaml [--seeds N --budget STEPS --jobs J]` runs it.
base: report_reward.yaml
budget: 1000000        # env steps per run: 489 iterations of 16 envs x 128 steps; a quarter starts at iteration 123
seeds: 3               # run seed s uses run.seed = brain.seed = s; the same seeds for every variant
threshold: 100.0       # native return that counts as reached for "env steps to the threshold"
jobs: 2                # runs trained at once (one core each)
variants:
  all_at_once:         # every joint learns from the start
    schedule.phases: [{start_fraction: 0.0, learn: [all]}]
  hips_first:          # knees hold the reference gait's action for the first quarter, then all learn
    schedule.phases: [{start_fraction: 0.0, learn: [hip]}, {start_fraction: 0.25, learn: [all]}]
  knees_first:         # the reverse: hips hold the reference's action for the first quarter
    schedule.phases: [{start_fraction: 0.0, learn: [knee]}, {start_fraction: 0.25, learn: [all]}]
  # Every joint learns from the start, but for different things in the first quarter: the hips (which move
  # the walker forward) for speed alone (goal reward, eq. 2), the knees for imitation alone (eq. 1); then both
  # for both (the base weights). Each agent's per-step reward stays in [0, 1] in both phases, as in the base.
  speed_hips_imitate_knees:
    schedule.phases:
      - {start_fraction: 0.0, learn: [all], weights: {hip: {goal: 1.0, imitation: 0.0}, knee: {goal: 0.0, imitation: 1.0}}}
      - {start_fraction: 0.25, learn: [all]}
