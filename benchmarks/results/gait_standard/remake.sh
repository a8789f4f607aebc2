#!/bin/bash
# Every kept gait-study run's best.pt on the standard evaluation (100 deterministic episodes on the held-out seeds
# 7,000,000 + i), one table: benchmarks/results/gait_standard/learning.md. Run from the repository root. Each run's
# evaluation is cached in its folder's fresh_eval/, so a second run only re-makes the tables.
# Made 2026-12-23 from a snapshot of commit bb4ad74 (53 runs, ~20 minutes on shared cores).
set -eu
R=benchmarks/results
args=()
for run in ablation_gait/runs/full ablation_gait/runs/no_coordination ablation_gait/runs/mlp_per_joint \
    gait/runs/gait_reward gait_alternation/runs/gait_alternation gait_alternation/runs/gait_curriculum \
    gait_alternation/runs/crossing_2 gait_alternation/runs/offset_1 gait_alternation/runs/bilateral_offset \
    gait_symmetry/runs/bilateral gait_symmetry/runs/bilateral_gait gait_symmetry/runs/mlp_symmetry \
    gait_stride/runs/stride gait_stride/runs/stride_flight gait_stride/runs/stride_half gait_stride/runs/stride_no_crossing \
    gait_clock/runs/imitation_clock gait_clock/runs/imitation_clock_offset gait_clock/runs/imitation_clock_stride \
    gait_clock/runs/imitation_clock_w0.5 gait_clock/runs/footfall_clock leg_clock/runs/leg_clock \
    bilateral_clock/runs/bilateral_clock large_selection/runs/large_selection; do
  args+=(--runs "${run%%/*}:${run##*/}=$R/$run/seed_*")
done
python benchmarks/learning.py "${args[@]}" --at 500000 1000000 1500000 2000000 --fresh-checkpoints best \
    --out $R/gait_standard
# Every run's curve, 54 runs x ~1,000 iterations with the run's path in each row: kept gzip-compressed (issue 49;
# pandas reads learning.csv.gz as it reads learning.csv).
gzip -9nf $R/gait_standard/learning.csv
