"""Options shared by sub-commands (config file and `--set` overrides)."""

from __future__ import annotations

import argparse

from decentral.config import Config, load_config

def add_config_options(parser: argparse.ArgumentParser, default: str | None = None,
                       config_help: str | None = None) -> None:
    parser.add_argument("--config", default=default, metavar="FILE",
                        help=config_help or f"YAML config (default: {default or 'the package defaults'}); every key is "
                             "documented in docs/reference/config.md")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override one config key, parsed with the key's type (repeatable), "
                             "e.g. --set ppo.learning_rate=1e-3")


def config_from_args(args: argparse.Namespace) -> Config:
    return load_config(args.config, args.overrides)


def add_checkpoint_option(parser: argparse.ArgumentParser) -> None:
    """`--checkpoint best|latest|ITERATION|PATH`, resolved by `decentral.assembly.checkpoint_choice`."""
    parser.add_argument("--checkpoint", default=None, metavar="best|latest|N|PATH",
                        help="which checkpoint: best (checkpoints/best.pt, the best evaluation during training), "
                             "latest (the newest checkpoints/model_N.pt), an iteration N (model_N.pt) or a "
                             "checkpoint file (default: best where the run has one, else latest)")


def add_workers_option(parser: argparse.ArgumentParser) -> None:
    """`--workers N`: processes stepping the walkers' physics in a batched evaluation (`resolve_workers`)."""
    parser.add_argument("--workers", type=int, default=None,
                        help="processes stepping the walkers' physics (default: 2 where the machine has 4 or more "
                             "cores and 20 or more episodes run, else 1; the physics bounds a batched evaluation, "
                             "and the episodes are the same for any count)")


def resolve_workers(workers: int | None, episodes: int) -> int:
    """`--workers` as given (checked), or `decentral.evaluation.rollout.default_workers(episodes)`."""
    from decentral.errors import UserError

    if workers is None:
        from decentral.evaluation.rollout import default_workers

        return default_workers(episodes)
    if not 1 <= workers <= 64:
        raise UserError(f"--workers must be in [1, 64], got {workers}")
    return workers


MAX_EPISODES = 100_000
SEED_MAX = 2**32 - 1  # what the environments' seeding accepts


def check_episode_options(episodes: int, seed: int) -> None:
    """`--episodes` and `--seed` of evaluate/inspect: episode i uses seed + i, so every seed must be valid."""
    from decentral.errors import UserError

    if not 1 <= episodes <= MAX_EPISODES:
        raise UserError(f"--episodes must be in [1, {MAX_EPISODES:,}], got {episodes}")
    if not 0 <= seed <= SEED_MAX - (episodes - 1):
        raise UserError(f"--seed must be in [0, 2**32 - 1] for every episode (seed + episode index), got {seed}")


def lock_if_inside(run_dir, out, command: str):
    """Lock `run_dir` while `command` writes into it (its `out` folder inside it); a context manager."""
    import contextlib
    from pathlib import Path

    from decentral.runners import run_lock

    run, target = Path(run_dir).resolve(), Path(out).resolve()
    if run == target or run in target.parents:
        return run_lock.locked(run_dir, f"wait for it to finish, or {command} into another folder with --out DIR"
                               if command == "evaluate" else "wait for it to finish (or stop it), then try again")
    return contextlib.nullcontext()
