"""`decentral ablate`: train each variant of an ablation for each seed, then aggregate."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ablate", help="train and compare ablation variants over seeds",
        description=(
            "Train every variant of the ablation file for every seed (finished runs are reused, interrupted "
            "ones resume; a run trained longer than the budget is evaluated at the budget), then write to "
            "<out>: ablation.md, ablation.csv (per variant: mean return over training, final return, env steps "
            "to the threshold, each mean with its 95% t-interval), ablation_vs_full.csv (each variant minus "
            "full, Welch's 95% interval, p-value, seeds needed for 80% power), ablation_runs.csv (per run) "
            "and ablation.png (learning curves, mean and 95% band). Ctrl-C stops the ablation: running runs "
            "save a checkpoint, queued ones do not start; the same command continues it."
        ),
    )
    parser.add_argument("--config", type=Path, default=Path("configs/ablation_coordination.yaml"), metavar="FILE",
                        help="ablation file (default: configs/ablation_coordination.yaml)")
    parser.add_argument("--seeds", type=int, default=None, help="seeds per variant (overrides the file)")
    parser.add_argument("--budget", type=int, default=None, metavar="STEPS",
                        help="env steps per run (overrides the file)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="runs trained at once (overrides the file; with --address: runs in flight, default "
                             "all, scheduled by the cluster)")
    parser.add_argument("--variants", nargs="+", default=None, metavar="NAME", help="only these variants")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: runs/<file stem>)")
    parser.add_argument("--keep-runs", type=Path, default=None, metavar="DIR",
                        help="also keep every finished run as a stripped run folder DIR/VARIANT/seed_S (config, "
                             "metrics, best.pt and the final checkpoint without optimiser or critic, ~100 KB): "
                             "`ablate --out DIR` reuses them like its own finished runs")
    from decentral.ablation.backend import BACKENDS

    parser.add_argument("--backend", choices=tuple(BACKENDS), default="local",
                        help="; ".join(f"{name}: {text}" for name, (text, _) in BACKENDS.items()))
    parser.add_argument("--address", default=None, metavar="ADDRESS",
                        help="with --backend ray: a running cluster (`auto` or the head node's host:port); "
                             "default: a local Ray started for this call")
    parser.add_argument("--cpus-per-run", type=float, default=1.0, metavar="N",
                        help="with --backend ray: CPUs each run's task asks for (default 1)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from decentral.ablation.aggregate import aggregate
    from decentral.ablation.spec import load_ablation
    from decentral.ablation.sweep import run_ablation
    from decentral.errors import UserError

    if args.backend != "ray" and (args.address is not None or args.cpus_per_run != 1.0):
        raise UserError("--address and --cpus-per-run need --backend ray")
    if not 0 < args.cpus_per_run <= 1024:
        raise UserError(f"--cpus-per-run must be a number in (0, 1024], got {args.cpus_per_run}")
    for name in ("seeds", "budget", "jobs"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise UserError(f"--{name} must be >= 1, got {value}")
    from decentral.io import check_writable_folder

    out = args.out or Path("runs") / args.config.stem
    check_writable_folder(out, "ablation folder", "" if args.out else "pass --out DIR")
    spec = load_ablation(args.config, seeds=args.seeds, budget=args.budget,
                         variants=args.variants, jobs=args.jobs)
    from decentral.commands.train import unreached_phases

    for variant in spec.variants:  # said once here, before hours of training (each run's train.log says it too);
        # on stdout with the ablation's progress, so that an error found later stays the one line on stderr
        if (text := unreached_phases(spec.config(variant, 0))) is not None:
            print(f"decentral ablate: warning: variant `{variant}`: {text} (the budget is "
                  f"{spec.budget:,} env steps)")
    jobs = None
    if args.keep_runs is not None:  # before the sweep: a bad --keep-runs must not wait for hours of training
        from decentral.ablation.keep import check_keep_targets
        from decentral.ablation.sweep import make_jobs

        jobs = make_jobs(spec, out)
        check_keep_targets(args.keep_runs, jobs)
    runs = run_ablation(spec, out, backend=args.backend, address=args.address, cpus_per_run=args.cpus_per_run,
                        max_in_flight=args.jobs)
    first = next(iter(runs.values()))[0]
    config = spec.config(first.variant, 0)
    steps = first.iterations * config.env.num_envs * config.ppo.num_steps_per_env
    command = shlex.join(["decentral", *sys.argv[1:]]) if sys.argv[1:2] == ["ablate"] else "decentral ablate"
    header = (f"Budget {spec.budget:,} env steps per run ({first.iterations} iterations = {steps:,} env steps), "
              f"seeds 0-{spec.seeds - 1}, threshold {spec.threshold:g}; made by `{command}`.")
    aggregate(runs, spec.threshold, out, header=header)
    if args.keep_runs is not None:
        from decentral.ablation.keep import check_keep_targets, keep_target
        from decentral.pretrained import keep_run_folders

        check_keep_targets(args.keep_runs, jobs)  # again: a run may have been started there during the sweep
        kept = keep_run_folders((job.run_dir, keep_target(args.keep_runs, job)) for job in jobs)
        print(f"kept {len(kept)} runs as stripped run folders in {args.keep_runs}/")
    print((out / "ablation.md").read_text())
    print(f"wrote {out}/ablation.md, ablation.csv, ablation_vs_full.csv, ablation_runs.csv, ablation.png")
    return 0
