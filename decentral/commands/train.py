"""`decentral train`: train a controller into a run folder (resumable)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from decentral.commands.common import DEFAULT_CONFIG, add_config_options
from decentral.config import load_config
from decentral.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    from decentral.runners.resume import CHANGEABLE_ON_RESUME

    parser = subparsers.add_parser(
        "train", help="train a controller with shared-critic PPO",
        description=(
            "Train the controller the config describes (default: per-joint BrainRNNs + coordination on the "
            "embedded synthetic connectome) with shared-critic PPO. Writes into the run folder: config.yaml "
            "(fully resolved), metrics.csv, tensorboard/, checkpoints/model_N.pt every run.save_interval "
            "iterations, and exported/policy.pt at the end. Ctrl-C saves a checkpoint first."
        ),
    )
    add_config_options(parser, default=None, config_help=(
        f"YAML config (default: {DEFAULT_CONFIG}; with --resume: the run's own config.yaml); every key is "
        "documented in docs/reference/config.md"))
    parser.add_argument("--run-dir", type=Path, default=None, metavar="DIR",
                        help="run folder (default: runs/<run.name>)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --run-dir from its latest checkpoint (iteration, optimiser, "
                             "normalisers, schedule phase, RNG) with the run's own config.yaml; run.iterations is "
                             f"the total to reach; --set may change only {', '.join(CHANGEABLE_ON_RESUME)}")
    parser.set_defaults(func=run)


def refuse_multi_process() -> None:
    """No config key asks for multi-GPU training (`setup.rsl_train_cfg` passes rsl_rl `multi_gpu: None`), but a
    `torchrun` launch (WORLD_SIZE > 1) would start several processes, each silently training its own copy
    into the same run folder, with no gradient all-reduce between them."""
    world = os.environ.get("WORLD_SIZE", "1").strip() or "1"
    if world != "1":
        raise UserError(f"WORLD_SIZE={world}: multi-process (multi-GPU) training is not supported; decentral "
                        "trains in one process (run it without torchrun / unset WORLD_SIZE)")


def run(args: argparse.Namespace) -> int:
    from decentral.io import check_writable_folder

    refuse_multi_process()
    resume_from = None
    if args.resume:
        from decentral.runners.resume import resume_point

        run_dir = args.run_dir or Path("runs") / load_config(args.config or DEFAULT_CONFIG, args.overrides).run.name
        point = resume_point(run_dir, args.config, args.overrides)
        config, resume_from = point.config, point.checkpoint
    else:
        config = load_config(args.config or DEFAULT_CONFIG, args.overrides)
        run_dir = args.run_dir or Path("runs") / config.run.name
        if (run_dir / "checkpoints").is_dir() and any((run_dir / "checkpoints").glob("model_*.pt")):
            raise UserError(f"run folder {run_dir} already holds checkpoints; use --resume to continue it "
                            f"or --run-dir to start a new one")
    check_writable_folder(run_dir, "run folder")
    for sub in ("checkpoints", "exported", "tensorboard"):
        if (run_dir / sub).exists():
            check_writable_folder(run_dir / sub, "run folder")
    from decentral.runners.train_runner import DecentralRunner

    runner = DecentralRunner(config, run_dir)
    last = runner.train(config.run.iterations, resume_from=resume_from)
    print(f"trained {runner.current_learning_iteration} iterations ({runner.env_steps} env steps) into {run_dir}; "
          f"last checkpoint {last}")
    return 0
