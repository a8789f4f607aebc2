"""Learning benchmark: the default decentral config vs rsl_rl's MLP baseline, return vs env steps.

    python benchmarks/learning.py --budget 3000000 --seeds 1 [--out runs/bench_learning] [--jobs 2]

Each (config, seed) is an ordinary `decentral train` run under OUT/<config>/seed_<s>/ (finished runs are
reused, interrupted ones resume). Writes OUT/learning.csv (config, seed, env_steps, mean_return per
iteration), OUT/learning.png (mean and 95% band per config) and prints final / best mean returns.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.ablation.aggregate import learning_curves  # noqa: E402
from decentral.ablation.run import train_one  # noqa: E402
from decentral.ablation.spec import AblationSpec  # noqa: E402
from decentral.io import atomic_write_text  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--budget", type=int, default=3_000_000, help="env steps per run")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel")
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "bench_learning")
    parser.add_argument("--configs", nargs="+", type=Path,
                        default=[REPO / "configs" / "default.yaml", REPO / "configs" / "mlp_baseline.yaml"])
    args = parser.parse_args()

    # One job per (config, seed), all in one pool so that --jobs runs the two configs side by side.
    specs = {config.stem: AblationSpec(path=config, base=config, budget=args.budget, seeds=args.seeds,
                                       threshold=0.0, jobs=1, variants={config.stem: {}}) for config in args.configs}
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {name: [pool.submit(train_one, spec, args.out, name, seed, print) for seed in range(args.seeds)]
                   for name, spec in specs.items()}
        runs = {name: [f.result() for f in fs] for name, fs in futures.items()}
    frames = []
    for name, dirs in runs.items():
        for seed, run_dir in enumerate(dirs):
            data = pd.read_csv(run_dir / "metrics.csv")
            frames.append(data[["env_steps", "mean_return"]].assign(config=name, seed=seed))
    table = pd.concat(frames)[["config", "seed", "env_steps", "mean_return"]]
    atomic_write_text(args.out / "learning.csv", table.to_csv(index=False))
    learning_curves(runs, args.out / "learning.png", title=f"learning: return vs env steps ({args.seeds} seed(s))")
    print(f"budget {args.budget} env steps, {args.seeds} seed(s)")
    for (name, seed), group in table.groupby(["config", "seed"]):
        print(f"{name:>14} seed {seed}: final mean return {group['mean_return'].iloc[-1]:8.1f}, "
              f"best {group['mean_return'].max():8.1f} at {int(group.loc[group['mean_return'].idxmax(), 'env_steps'])} steps")
    print(f"wrote {args.out / 'learning.csv'} and {args.out / 'learning.png'}")


if __name__ == "__main__":
    main()
