"""Welch comparisons between labels of this study's robustness table (the page's claims), from robustness.csv.

    python benchmarks/results/changing_body/robustness/compare.py   # writes comparisons.md beside this file

Per run: its mean return over the intact episodes of a case (`all`: its mean over the cases, as the summary's
`all` row); then, per pair of labels, the difference in mean over runs with its Welch-Satterthwaite 95% interval
and Welch's two-sided p (scipy). Five pairs x four cases, 20 tests: read a single p-value with that many in mind.
"""

from pathlib import Path

import pandas as pd
from scipy import stats

from decentral.evaluation.robustness import run_case_means

HERE = Path(__file__).resolve().parent
PAIRS = [("full", "default"), ("mlp_baseline_body", "mlp_baseline"), ("no_coordination", "full"),
         ("mlp_per_joint", "full"), ("mlp_baseline_body", "full")]
CASES = ["all", "native", "iid", "ood"]

per_run = run_case_means(pd.read_csv(HERE / "robustness.csv"))  # the summary's per-run means, `all` included
lines = ["Difference in mean return over runs (a - b) [Welch 95% interval], Welch's p; n = runs per label; 20 tests in this table.", "",
         "| case | a | b | a | b | a - b [95% CI] | p |", "|---|---|---|---|---|---|---|"]
for case in CASES:
    for a, b in PAIRS:
        x = per_run[(per_run.label == a) & (per_run.case == case)].ret.to_numpy()
        y = per_run[(per_run.label == b) & (per_run.case == case)].ret.to_numpy()
        test = stats.ttest_ind(x, y, equal_var=False)
        ci = test.confidence_interval()
        lines.append(f"| {case} | {a} | {b} | {x.mean():.1f} (n={len(x)}) | {y.mean():.1f} (n={len(y)}) | "
                     f"{x.mean() - y.mean():.1f} [{ci.low:.1f}, {ci.high:.1f}] | {test.pvalue:.3f} |")
(HERE / "comparisons.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
