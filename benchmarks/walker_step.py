"""The walker tick alone: gymnasium's `BipedalWalker.step` against the project's `Walker.step` (bitwise the same
steps: tests/envs/test_walker.py), with and without the lidar's ray casts, side by side in one run.

Each variant steps one walker with the same pre-recorded actions (gymnasium's scripted walker on seed 0: 1,500
steps of walking, real contacts, not a fall after 50 steps), from the same reset; the variants are timed in
turn, `--rounds` times, and each figure is its median (robust to a round where another process took the CPU).
Box2D's `world.Step` is timed alone too: the floor that no Python work removes.

    python benchmarks/walker_step.py [--steps 1500] [--rounds 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

from decentral.errors import UserError  # noqa: E402


def _recorded_actions(steps: int, seed: int = 0):
    import numpy as np
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalker, BipedalWalkerHeuristics

    env, teacher = BipedalWalker(), BipedalWalkerHeuristics()
    obs, _ = env.reset(seed=seed)
    actions = []
    for _ in range(steps):
        action = teacher.step_heuristic(obs).astype(np.float32)
        actions.append(action)
        obs, _, terminated, _, _ = env.step(action)
        if terminated:
            break
    env.close()
    return actions


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    if not 10 <= args.steps <= 100_000 or not 1 <= args.rounds <= 100:
        raise UserError(f"--steps must be in [10, 100000] and --rounds in [1, 100], got {args.steps}, {args.rounds}")
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalker

    from envs.joint_walker.walker import Walker

    actions = _recorded_actions(args.steps)
    variants = {
        "gymnasium BipedalWalker.step": lambda: BipedalWalker(),
        "Walker.step": lambda: Walker(),
        "Walker.step, no ray casts": lambda: Walker(lidar_rays=False),
    }
    times: dict[str, list[float]] = {name: [] for name in [*variants, "Box2D world.Step alone"]}
    for _ in range(args.rounds):
        for name, make in variants.items():
            walker = make()
            walker.reset(seed=0)
            start = time.perf_counter()
            for action in actions:
                walker.step(action)
            times[name].append(time.perf_counter() - start)
            if name == "Walker.step":  # the same walk, the motors set and Box2D stepped, nothing else
                walker.reset(seed=0)
                world = walker.world
                start = time.perf_counter()
                for action in actions:
                    for joint, a in zip(walker.joints, action.tolist()):
                        joint.maxMotorTorque = 80.0 * min(abs(a), 1.0)
                        joint.motorSpeed = 4.0 if a > 0 else -4.0
                    world.Step(1.0 / 50, 180, 60)
                times["Box2D world.Step alone"].append(time.perf_counter() - start)
            walker.close()
    result = {name: statistics.median(t) / len(actions) * 1e6 for name, t in times.items()}
    base = result["gymnasium BipedalWalker.step"]
    print(f"one walker, {len(actions)} steps of gymnasium's scripted walk (seed 0), median of {args.rounds} rounds:")
    for name, us in result.items():
        print(f"  {name:>30}: {us:7.1f} us a step  {base / us:5.2f}x")
    print("  (x: speed-up over gymnasium's step; 'world.Step alone' sets the motors and steps Box2D, nothing else)")
    return result


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/walker_step.py", lambda argv: (main(argv), 0)[1]))
