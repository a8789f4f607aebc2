"""Options shared by sub-commands (config file and `--set` overrides)."""

from __future__ import annotations

import argparse

from decentral.config import Config, load_config

DEFAULT_CONFIG = "configs/default.yaml"


def add_config_options(parser: argparse.ArgumentParser, default: str | None = DEFAULT_CONFIG,
                       config_help: str | None = None) -> None:
    parser.add_argument("--config", default=default, metavar="FILE",
                        help=config_help or f"YAML config (default: {default}); every key is documented in docs/reference/config.md")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override one config key, parsed with the key's type (repeatable), "
                             "e.g. --set ppo.learning_rate=1e-3")


def config_from_args(args: argparse.Namespace) -> Config:
    return load_config(args.config, args.overrides)


def add_checkpoint_option(parser: argparse.ArgumentParser) -> None:
    """`--checkpoint best|latest|ITERATION|PATH`, resolved by `decentral.evaluation.checkpoint_choice`."""
    parser.add_argument("--checkpoint", default=None, metavar="best|latest|N|PATH",
                        help="which checkpoint: best (checkpoints/best.pt, the best evaluation during training), "
                             "latest (the newest checkpoints/model_N.pt), an iteration N (model_N.pt) or a "
                             "checkpoint file (default: best where the run has one, else latest)")
