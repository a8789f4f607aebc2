"""`decentral train`: train a controller into a run folder (resumable)."""

from __future__ import annotations

import argparse
from pathlib import Path

from decentral.commands.common import add_config_options, config_from_args
from decentral.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train", help="train a controller with shared-critic PPO",
        description=(
            "Train the controller the config describes (default: per-joint BrainRNNs + coordination on the "
            "embedded synthetic connectome) with shared-critic PPO. Writes into the run folder: config.yaml "
            "(fully resolved), metrics.csv, tensorboard/, checkpoints/model_N.pt every run.save_interval "
            "iterations, and exported/policy.pt at the end. Ctrl-C saves a checkpoint first."
        ),
    )
    add_config_options(parser)
    parser.add_argument("--run-dir", type=Path, default=None, metavar="DIR",
                        help="run folder (default: runs/<run.name>)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --run-dir from its latest checkpoint (iteration, optimiser, "
                             "normalisers, schedule phase, RNG); run.iterations is the total to reach")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    run_dir = args.run_dir or Path("runs") / config.run.name
    if args.resume:
        from decentral.runners.checkpoint import latest_checkpoint

        if not run_dir.is_dir() or latest_checkpoint(run_dir) is None:
            raise UserError(f"--resume: no checkpoint in {run_dir / 'checkpoints'}")
    elif (run_dir / "checkpoints").is_dir() and any((run_dir / "checkpoints").glob("model_*.pt")):
        raise UserError(f"run folder {run_dir} already holds checkpoints; use --resume to continue it "
                        f"or --run-dir to start a new one")
    from decentral.runners.train_runner import DecentralRunner

    runner = DecentralRunner(config, run_dir)
    last = runner.train(config.run.iterations, resume=args.resume)
    print(f"trained {runner.current_learning_iteration} iterations ({runner.env_steps} env steps) into {run_dir}; "
          f"last checkpoint {last}")
    return 0
