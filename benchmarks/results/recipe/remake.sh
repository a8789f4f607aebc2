#!/bin/bash
# The recipe screen's tables (docs/results/recipe.md) from its kept runs: the selection block (8,000,000 + i, the
# choice between knobs) and the standard evaluation (7,000,000 + i) of best.pt and of the end, then each setting
# against the default. Run from the repository root. Every evaluation is cached in the kept runs' fresh_eval/, so
# this only re-makes the tables. Made 2026-12-25 from the full runs (runs/recipe_screen, runs/recipe_3M, trained
# from a snapshot of commit d41f25e) with --keep-runs benchmarks/results/recipe/runs.
set -eu
PY=${PY:-python}
R=benchmarks/results/recipe
K=$R/runs
SETS=(--runs "default=benchmarks/results/headline/runs/default/seed_[01]")
for s in return_norm anneal rn_anneal rn_gamma999 fall_10 rn_gamma999_fall_10; do
  SETS+=(--runs "$s=$K/$s/seed_*")
done
THREE=(--runs "rn_gamma999_3M=$K/rn_gamma999_3M/seed_*")
$PY benchmarks/learning.py --out $R/selection --fresh-episodes 100 --fresh-seed 8000000 --at 500000 1000000 1500000 \
    "${SETS[@]}" "${THREE[@]}"
$PY benchmarks/learning.py --out $R/screen --fresh-episodes 100 --fresh-seed 7000000 --at 500000 1000000 1500000 "${SETS[@]}"
$PY benchmarks/learning.py --out $R/3M --fresh-episodes 100 --fresh-seed 7000000 --at 1500000 3000000 "${THREE[@]}"
$PY benchmarks/study_table.py $R/screen/learning_runs.csv --reference default --out $R/screen/study_table.md
$PY benchmarks/study_table.py $R/selection/learning_runs.csv --reference default --out $R/selection/study_table.md
for d in selection screen 3M; do gzip -n -f $R/$d/learning.csv; done  # the curves, ~0.7 MB each plain
