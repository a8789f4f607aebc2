"""Evaluation speed: N deterministic episodes of one checkpoint, batched (`run_episodes`: one batched actor step
per tick over a vector of walkers) against one at a time (`run_episode` in the PettingZoo env), side by side.

Both run the same episodes (the same seeds; `tests/evaluation/test_evaluation_batched.py` checks they are equal episode by
episode), so the ratio is the speed-up alone. The two are timed in alternation, `--rounds` times each, and each
figure is its median over rounds (robust to a round where another process took the CPU). The batched path is
bounded by the physics: every walker is stepped in Python, one after the other, until the longest episode ends.
Goal (issue 34): >= 5x for 100 episodes of the default controller.

It also times `--before` episodes (10) one at a time on gymnasium's own `BipedalWalker.step` instead of the
project's (`envs.joint_walker.walker`, bitwise the same episodes): how long the evaluation took before the batched
path and the project's walker tick, the yardstick of issue 34's "100 episodes in about the time 10 take now".

    python benchmarks/evaluation_speed.py [--pretrained default | --run RUN_DIR] [--episodes 100] [--rounds 1] [--workers 1 2] [--before 10]
"""

from __future__ import annotations

import argparse
import contextlib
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
    parser.add_argument("--before", type=int, default=10,
                        help="episodes timed one at a time on gymnasium's walker step (0: skip)")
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
        if args.before:
            with gymnasium_step():
                start = time.perf_counter()
                before_steps = sum(run_episode(policy, seed).length for seed in seeds[:args.before])
                times.setdefault(f"{args.before} before", []).append(time.perf_counter() - start)
    result = {name: statistics.median(t) for name, t in times.items()}
    print(f"{args.episodes} episodes ({steps:,} env steps) of {args.run or 'pretrained ' + args.pretrained}, "
          f"median of {args.rounds} round(s):")
    for name, seconds in result.items():
        if name.endswith(" before"):
            continue
        print(f"  {name:>22}: {seconds:7.1f} s  {args.episodes / seconds:6.2f} episodes/s  "
              f"{steps / seconds:8.0f} env steps/s  {result['one at a time'] / seconds:5.2f}x")
    print("  (x: speed-up over one at a time; goal >= 5x)")
    if args.before:
        before = result[f"{args.before} before"]
        print(f"  {args.before} episodes ({before_steps:,} env steps) one at a time on gymnasium's walker step "
              f"(before issue 34): {before:.1f} s, {before_steps / before:.0f} env steps/s; "
              f"{args.episodes} batched now take " + ", ".join(
                  f"{result[f'batched, {w} worker(s)'] / before:.2f}x that ({w} worker(s))" for w in args.workers))
    return {**result, "episodes": args.episodes, "env_steps": steps}


@contextlib.contextmanager
def gymnasium_step():
    """The project's walkers step with gymnasium's own `BipedalWalker.step` (the same episodes, bitwise:
    tests/envs/test_walker.py), as before the project's tick."""
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalker

    from envs.joint_walker.walker import Walker

    own = Walker.step
    Walker.step = BipedalWalker.step
    try:
        yield
    finally:
        Walker.step = own


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/evaluation_speed.py", lambda argv: (main(argv), 0)[1]))
