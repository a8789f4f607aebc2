"""`decentral ablate`: train each variant of an ablation for each seed, then aggregate."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ablate", help="train and compare ablation variants over seeds",
        description=(
            "Train every variant of the ablation file for every seed (runs already finished are reused, "
            "interrupted ones resume), then write <out>/ablation.md and ablation.csv (final return, mean "
            "return over the last 10%% of training, env steps to the return threshold; mean +- 95%% CI over "
            "seeds) and ablation.png (learning curves, mean and band per variant)."
        ),
    )
    parser.add_argument("--config", type=Path, default=Path("configs/ablation_coordination.yaml"), metavar="FILE",
                        help="ablation file (default: configs/ablation_coordination.yaml)")
    parser.add_argument("--seeds", type=int, default=None, help="seeds per variant (overrides the file)")
    parser.add_argument("--budget", type=int, default=None, metavar="STEPS",
                        help="env steps per run (overrides the file)")
    parser.add_argument("--jobs", type=int, default=None, help="runs trained in parallel (overrides the file)")
    parser.add_argument("--variants", nargs="+", default=None, metavar="NAME", help="only these variants")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: runs/<file stem>)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from decentral.ablation.aggregate import aggregate
    from decentral.ablation.run import run_ablation
    from decentral.ablation.spec import load_ablation
    from decentral.errors import UserError

    spec = load_ablation(args.config, seeds=args.seeds, budget=args.budget)
    if args.jobs is not None:
        spec.jobs = max(1, args.jobs)
    if args.variants:
        unknown = [v for v in args.variants if v not in spec.variants]
        if unknown:
            raise UserError(f"unknown variant(s) {', '.join(unknown)}; {args.config} has {', '.join(spec.variants)}")
        spec.variants = {v: spec.variants[v] for v in args.variants}
    out = args.out or Path("runs") / args.config.stem
    runs = run_ablation(spec, out)
    aggregate(runs, spec.threshold, out)
    print((out / "ablation.md").read_text())
    print(f"wrote {out}/ablation.md, ablation.csv, ablation.png")
    return 0
