"""Evaluation speed: N deterministic episodes of one checkpoint, batched (`run_episodes`: one batched actor step
per tick over a vector of walkers) against one at a time (`run_episode` in the PettingZoo env), side by side.

Both run the same episodes (the same seeds; `tests/evaluation/test_evaluation_batched.py` checks they are equal episode by
episode), so the ratio is the speed-up alone. The two are timed in alternation, `--rounds` times each, and each
figure is its median over rounds (robust to a round where another process took the CPU). The batched path is
bounded by the physics: every walker is stepped in Python, one after the other, until the longest episode ends.
Goal (issue 34): >= 5x for 100 episodes of the default controller.

    python benchmarks/evaluation_speed.py [--pretrained default | --run RUN_DIR] [--episodes 100] [--rounds 1] [--workers 1 2]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

from decentral.config.seed_blocks import STANDARD_SEED  # noqa: E402
from decentral.errors import UserError  # noqa: E402


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pretrained", default="default", help="a shipped controller (default: default)")
    parser.add_argument("--run", type=Path, default=None, help="a run folder instead (its default checkpoint)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--seed", type=int, default=STANDARD_SEED, help="first episode's seed (the standard block)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1],
                        help="physics processes of the batched path (each timed; e.g. --workers 1 2)")
    args = parser.parse_args(argv)
    if not 1 <= args.episodes <= 10_000 or not 1 <= args.rounds <= 100:
        raise UserError(f"--episodes must be in [1, 10000] and --rounds in [1, 100], got {args.episodes}, "
                        f"{args.rounds}")
    import torch

    from decentral.assembly.policy import load_trained_policy
    from decentral.evaluation.rollout import run_episode, run_episodes
    from decentral.pretrained import pretrained_run_dir

    torch.set_num_threads(1)  # as training and evaluation run (run.torch_threads)
    policy = load_trained_policy(args.run or pretrained_run_dir(args.pretrained))
    seeds = [args.seed + i for i in range(args.episodes)]
    if any(not 1 <= w <= 64 for w in args.workers):
        raise UserError(f"--workers must be in [1, 64], got {args.workers}")
    times = {"one at a time": [], **{f"batched, {w} worker(s)": [] for w in args.workers}}
    steps = 0
    for _ in range(args.rounds):
        for workers in args.workers:
            start = time.perf_counter()
            batched = run_episodes(policy, seeds, workers=workers)
            times[f"batched, {workers} worker(s)"].append(time.perf_counter() - start)
        start = time.perf_counter()
        for seed in seeds:
            run_episode(policy, seed)
        times["one at a time"].append(time.perf_counter() - start)
        steps = sum(e.length for e in batched)
    result = {name: statistics.median(t) for name, t in times.items()}
    print(f"{args.episodes} episodes ({steps:,} env steps) of {args.run or 'pretrained ' + args.pretrained}, "
          f"median of {args.rounds} round(s):")
    for name, seconds in result.items():
        print(f"  {name:>22}: {seconds:7.1f} s  {args.episodes / seconds:6.2f} episodes/s  "
              f"{steps / seconds:8.0f} env steps/s  {result['one at a time'] / seconds:5.2f}x")
    print("  (x: speed-up over one at a time; goal >= 5x)")
    return {**result, "episodes": args.episodes, "env_steps": steps}


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/evaluation_speed.py", lambda argv: (main(argv), 0)[1]))
