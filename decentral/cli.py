"""The `decentral` command line: one sub-command per job, each defined in `decentral/commands/`.

Every module in `decentral.commands` exposes `register(subparsers)`, which adds its parser and sets
`func` (called with the parsed arguments). A `UserError` becomes one line on stderr and exit code 2;
`--debug` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys

from decentral import __version__
from decentral.errors import run_main

COMMAND_MODULES = ("train", "clone", "evaluate", "inspect", "robustness", "ablate", "connectome", "reference", "bench")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="decentral",
        description=(
            "Train connectome-constrained, decentralised controllers (one BrainRNN per joint of "
            "BipedalWalker plus a coordination BrainRNN) with shared-critic PPO."
        ),
    )
    parser.add_argument("--version", action="version", version=f"decentral {__version__}")
    parser.add_argument("--debug", action="store_true", help="show full tracebacks instead of one-line errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    import importlib

    for name in COMMAND_MODULES:
        module = importlib.import_module(f"decentral.commands.{name}")
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # The one-line error path every entry point shares (decentral.errors.run_main): parsing happens inside it too,
    # so a bad option is one line naming it, and `--debug` anywhere keeps the traceback.
    return run_main("decentral", _parse_and_run, argv)


def _parse_and_run(argv: list[str]) -> int:
    from decentral.errors import UserError

    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # named by the sub-command's parser, whose --help lists its options
        prog = f"decentral {args.command}" if args.command else "decentral"
        error = UserError(f"unrecognized arguments: {' '.join(unknown)} (see {prog} --help)")
        error.prog = prog
        raise error
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except UserError as error:
        error.prog = error.prog or f"decentral {args.command}"
        raise


if __name__ == "__main__":
    sys.exit(main())
