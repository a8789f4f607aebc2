"""`decentral bench`: run one of the benchmark scripts in `benchmarks/` and print its figures."""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

from decentral.errors import UserError

BENCHMARKS = {
    "brainrnn_speed": "BrainRNN construction, forward calls/s and forward+backward time",
    "env_overhead": "steps/s of parallel_env and the training path vs raw Gymnasium",
    "train_throughput": "env-steps/s of the training loop, decentral vs MLP baseline",
    "learning": "return vs env steps per seed of labelled settings (default: default config vs MLP baseline)",
    "update_profile": "seconds per phase of one PPO update, decentral (chunked or not) vs MLP baseline",
    "init_gradients": "first-update gradient norm and chaos growth of each BrainRNN initialisation",
    "sequence_blocks": "dense vs CSR edge blocks in the training sequence pass, per block and for the union",
    "schedule_study": "tables, learning curves and per-run evaluation (imitation per joint) of an ablation",
    "connectome_scale": "time and peak memory of load, summary, selection and controller build at 1/8 to full MANC size",
}


def benchmarks_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "benchmarks"


def register(subparsers: argparse._SubParsersAction) -> None:
    listing = "; ".join(f"{name}: {text}" for name, text in BENCHMARKS.items())
    parser = subparsers.add_parser(
        "bench", help="run a benchmark script from benchmarks/",
        description=f"Run benchmarks/NAME.py with the remaining arguments (NAME --help for its options). {listing}.",
    )
    parser.add_argument("name", choices=sorted(BENCHMARKS), metavar="NAME", help=", ".join(sorted(BENCHMARKS)))
    parser.add_argument("args", nargs=argparse.REMAINDER, help="arguments passed to the benchmark")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    script = benchmarks_dir() / f"{args.name}.py"
    if not script.is_file():
        raise UserError(f"benchmark script {script} not found (benchmarks/ ships with the source checkout)")
    sys.argv = [str(script), *args.args]
    runpy.run_path(str(script), run_name="__main__")
    return 0
