"""Environment overhead: per-joint walker vs the raw Gymnasium BipedalWalker, side by side.

Measures environment steps per second with the same pre-generated uniform
random actions for every contender (action sampling is left out: it is the
caller's cost, the same for all):

- ``gym.make``: ``gymnasium.make("BipedalWalker-v3")`` (TimeLimit, order and
  env-checker wrappers), the usual single-agent baseline;
- ``raw class``: the unwrapped ``BipedalWalker`` class, the physics floor;
- ``raw class x N``: N unwrapped walkers stepped in a Python loop, the
  like-for-like floor of the training path (N Box2D worlds share the CPU
  caches, which costs Box2D itself 10-20% per step against one world);
- ``parallel_env``: the PettingZoo ParallelEnv (dict actions in, per-agent
  observations, rewards with every term and infos out);
- ``vec xN wW``: ``JointWalkerVecEnv(N, workers=W)``, the training path,
  counted in environment steps (N per call).

The contenders run interleaved in short chunks (round robin), so a load
change on a shared machine hits all of them alike. Each contender's figure is
its median over rounds of steps/s (robust to rounds where another process
took the CPU); the mean over all steps is in the JSON output too.
Target: >= 0.9x the raw environment.

    python benchmarks/env_overhead.py [--steps 4000] [--num-envs 16] [--workers 1 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

import gymnasium as gym  # noqa: E402
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker  # noqa: E402

from envs.joint_walker import AGENTS, JointWalkerVecEnv, RewardWeights, parallel_env  # noqa: E402

# All reward terms active, so the benchmark pays for everything the env computes.
WEIGHTS = RewardWeights(native=0.5, goal=0.1, imitation=0.4)


class GymMake:
    def __init__(self):
        self.env = gym.make("BipedalWalker-v3")
        self.env.reset(seed=0)

    def run(self, actions: np.ndarray) -> int:
        env = self.env
        for action in actions.reshape(-1, 4):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return actions.size // 4


class RawClass:
    def __init__(self, copies: int = 1):
        self.envs = [BipedalWalker() for _ in range(copies)]
        self.steps = [0] * copies
        for j, env in enumerate(self.envs):
            env.reset(seed=j)

    def run(self, actions: np.ndarray) -> int:
        envs, steps = self.envs, self.steps
        for action in actions.reshape(-1, len(envs), 4):
            for j, env in enumerate(envs):
                _, _, terminated, _, _ = env.step(action[j])
                steps[j] += 1
                if terminated or steps[j] >= 1600:  # BipedalWalker-v3's time limit
                    env.reset()
                    steps[j] = 0
        return actions.size // 4


class Parallel:
    def __init__(self):
        self.env = parallel_env(reward_weights=WEIGHTS)
        self.env.reset(seed=0)

    def prepare(self, actions: np.ndarray) -> list[dict]:
        return [{a: action[i : i + 1] for i, a in enumerate(AGENTS)} for action in actions.reshape(-1, 4)]

    def run(self, dicts: list[dict]) -> int:
        env = self.env
        for action in dicts:
            env.step(action)
            if not env.agents:
                env.reset()
        return len(dicts)


class Vec:
    def __init__(self, num_envs: int, workers: int):
        self.num_envs = num_envs
        self.env = JointWalkerVecEnv(num_envs, seed=0, workers=workers, reward_weights=WEIGHTS)
        self.env.reset()
        self.env.step(np.zeros((num_envs, 4), np.float32))  # workers: first round trip out of the timing

    def run(self, actions: np.ndarray) -> int:
        for action in actions.reshape(-1, self.num_envs, 4):
            self.env.step(action)
        return actions.size // 4


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000, help="environment steps per contender")
    parser.add_argument("--num-envs", type=int, default=16)
    parser.add_argument("--workers", type=int, nargs="+", default=[1], help="worker counts of the vec env to measure")
    parser.add_argument("--chunk", type=int, default=64, help="steps per contender per round (a multiple of --num-envs)")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)
    from decentral.errors import UserError

    if not 1 <= args.num_envs <= 4096 or args.steps < 1 or args.chunk < 1:
        raise UserError(f"--num-envs must be in [1, 4096] and --steps, --chunk >= 1, got --num-envs {args.num_envs}, "
                        f"--steps {args.steps}, --chunk {args.chunk}")
    if not all(1 <= w <= args.num_envs for w in args.workers):
        raise UserError(f"--workers must each be in [1, --num-envs {args.num_envs}], got {args.workers}")
    n = args.num_envs
    chunk = max(n, args.chunk // n * n)
    rounds = max(1, args.steps // chunk)

    contenders = {
        "gym.make": GymMake(),
        "raw class": RawClass(),
        f"raw class x{n}": RawClass(n),
        "parallel_env": Parallel(),
    }
    for w in args.workers:
        contenders[f"vec x{n} w{w}"] = Vec(n, w)

    rng = np.random.default_rng(0)
    elapsed = dict.fromkeys(contenders, 0.0)
    done = dict.fromkeys(contenders, 0)
    per_round: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(rounds):
        actions = rng.uniform(-1, 1, (chunk, 4)).astype(np.float32)
        for name, c in contenders.items():
            payload = c.prepare(actions) if hasattr(c, "prepare") else actions
            start = time.perf_counter()
            steps = c.run(payload)
            dt = time.perf_counter() - start
            done[name] += steps
            elapsed[name] += dt
            per_round[name].append(steps / dt)
    for c in contenders.values():
        if isinstance(c, Vec):
            c.env.close()

    rate = {name: float(np.median(per_round[name])) for name in contenders}
    mean_rate = {name: done[name] / elapsed[name] for name in contenders}
    base, base_n = rate["raw class"], rate[f"raw class x{n}"]
    print(f"{rounds} rounds x {chunk} steps per contender, interleaved; median steps/s over rounds; {os.cpu_count()} CPUs")
    print(f"{'contender':<18}{'steps/s':>10}{'/gym.make':>11}{'/raw class':>12}{f'/raw x{n}':>10}")
    for name, r in rate.items():
        print(f"{name:<18}{r:>10.0f}{r / rate['gym.make']:>11.3f}{r / base:>12.3f}{r / base_n:>10.3f}")
    result = {
        "steps_per_contender": rounds * chunk,
        "num_envs": n,
        "cpus": os.cpu_count(),
        "steps_per_s": rate,
        "steps_per_s_mean": mean_rate,
        "ratio_to_gym_make": {k: v / rate["gym.make"] for k, v in rate.items()},
        "ratio_to_raw_class": {k: v / base for k, v in rate.items()},
        f"ratio_to_raw_class_x{n}": {k: v / base_n for k, v in rate.items()},
    }
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/env_overhead.py", main))
