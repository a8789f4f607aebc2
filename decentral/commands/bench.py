"""`decentral bench`: run one of the benchmark scripts in `benchmarks/` and print its figures."""

from __future__ import annotations

import argparse
import ast
import runpy
import sys
from pathlib import Path

from decentral.errors import UserError


def benchmarks_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "benchmarks"


def discover(folder: Path | None = None) -> dict[str, str]:
    """`{name: first line of its docstring}` for every `benchmarks/NAME.py`: adding a benchmark is adding the file."""
    folder = benchmarks_dir() if folder is None else folder
    found = {}
    for script in sorted(folder.glob("*.py")) if folder.is_dir() else []:
        if script.name.startswith("_"):
            continue
        doc = ast.get_docstring(ast.parse(script.read_text(), filename=str(script))) or ""
        found[script.stem] = doc.strip().splitlines()[0].rstrip(".") if doc.strip() else "(no description)"
    return found


def register(subparsers: argparse._SubParsersAction) -> None:
    benchmarks = discover()
    listing = "; ".join(f"{name}: {text}" for name, text in benchmarks.items())
    parser = subparsers.add_parser(
        "bench", help="run a benchmark script from benchmarks/",
        description=f"Run benchmarks/NAME.py with the remaining arguments (NAME --help for its options). {listing}.",
    )
    parser.add_argument("name", choices=sorted(benchmarks) or None, metavar="NAME", help=", ".join(sorted(benchmarks)))
    parser.add_argument("args", nargs=argparse.REMAINDER, help="arguments passed to the benchmark")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    script = benchmarks_dir() / f"{args.name}.py"
    if not script.is_file():
        raise UserError(f"benchmark script {script} not found (benchmarks/ ships with the source checkout)")
    sys.argv = [str(script), *args.args]
    runpy.run_path(str(script), run_name="__main__")
    return 0
