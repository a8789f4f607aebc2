"""One-off: re-key the changing-body study's cached robustness episodes from the old (path, size, mtime) key to
the content key (`policy_key`). The episodes are not re-run: each cached file is matched to its run by label and
seed, and its row count is checked against the full command's (every case, every lesion on native/iid/ood, 5
episodes)."""
import hashlib, json, sys
from pathlib import Path
import pandas as pd
from decentral.assembly.checkpoint_choice import choose_checkpoint
from decentral.assembly.policy import load_trained_policy
from decentral.evaluation.lesions import lesion_names
from decentral.evaluation.robustness import SUITE_VERSION, policy_key
from decentral.evaluation.robustness_suite import SUITE
from decentral.pretrained import pretrained_run_dir

R = Path("benchmarks/results")
cache = R / "changing_body/robustness/per_run"
runs = {f"default_seed{k}": R / f"headline/runs/default/seed_{k}" for k in range(3)}
runs |= {f"mlp_baseline_seed{k}": R / f"headline/runs/mlp_baseline/seed_{k}" for k in range(3)}
runs |= {f"full_seed{k}": R / f"changing_body/runs/full/seed_{k}" for k in range(3)}
runs |= {f"no_coordination_seed{k}": R / f"changing_body/runs/no_coordination/seed_{k}" for k in range(2)}
runs["pretrained_default_seed0"] = pretrained_run_dir("default")
cases, lesion_cases, episodes = list(SUITE), ["native", "iid", "ood"], 5
for stem, run_dir in runs.items():
    chosen = choose_checkpoint(run_dir, "best")
    policy = load_trained_policy(run_dir, "best")
    expected = (len(cases) + len(lesion_names(policy)) * len(lesion_cases)) * episodes
    key = hashlib.sha256(json.dumps([SUITE_VERSION, policy_key(chosen.payload), cases, None, lesion_cases, episodes]
                                    ).encode()).hexdigest()[:16]
    old = [p for p in sorted(cache.glob(f"{stem}_*.csv")) if len(pd.read_csv(p)) == expected]
    assert len(old) == 1, (stem, [(p.name, len(pd.read_csv(p))) for p in cache.glob(f"{stem}_*.csv")], expected)
    new = cache / f"{stem}_{key}.csv"
    if old[0] != new:
        old[0].rename(new)
    print(stem, old[0].name, "->", new.name, expected, "rows")
