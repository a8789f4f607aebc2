"""`decentral evaluate`: placeholder until its issue lands."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("evaluate", help="(not implemented yet)", description="(not implemented yet)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from decentral.errors import UserError

    raise UserError("`decentral evaluate` is not implemented yet")
