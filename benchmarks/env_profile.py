"""Where an env step of the training path goes: the default config's rsl_rl view of the batched walker, stepped
with uniform random actions, under cProfile, each function's own time put in one of a few parts.

    python benchmarks/env_profile.py [--steps 512] [--workers 1]

Prints the env-steps/s without the profiler (the same steps, timed first), then, per env step, the microseconds
of each part by cProfile's own time: Box2D's physics (`world.Step`), Box2D's ray casts and their Python callback
(gymnasium's lidar; the code before issue 47), the contact callbacks, the walker's Python tick, the batched lidar
(`envs/joint_walker/lidar.py`), the terrain rebuilt at resets, the per-joint layer (observations, rewards, gait
signals, phase: `envs/joint_walker/*`), the rsl_rl adapter (tensors, TensorDicts: `decentral/adapters`,
tensordict, torch), NumPy and other built-ins, and the rest. cProfile slows Python-heavy parts more than C++
ones, so the parts are shares of a profiled step, the first line the real speed. Runs the code it is started
from: run it from another checkout (`python OTHER/benchmarks/env_profile.py`) to profile that code.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

#: (part, test on (file, function)) in order: the first part whose test holds takes the function's own time.
PARTS = [
    ("Box2D physics (world.Step)", lambda f, n: "b2World_Step" in n),
    ("Box2D ray casts + gym's lidar callback", lambda f, n: "b2World_RayCast" in n or n == "ReportFixture"),
    ("contact callbacks", lambda f, n: n in ("BeginContact", "EndContact", "b2BodyCompare", "__bodyeq")),
    ("walker tick, Python (walker.py)", lambda f, n: f.endswith("joint_walker/walker.py")),
    ("batched lidar (lidar.py)", lambda f, n: f.endswith("joint_walker/lidar.py")),
    ("terrain and bodies at resets", lambda f, n: "bipedal_walker.py" in f or "Box2D" in f or "Create" in n
     or "Destroy" in n),
    ("per-joint layer (envs/joint_walker)", lambda f, n: "envs/joint_walker" in f),
    ("rsl_rl adapter (tensors, TensorDicts)", lambda f, n: "decentral/adapters" in f or "tensordict" in f
     or "torch" in f or "as_tensor" in n),
    ("NumPy and other built-ins", lambda f, n: f == "~" or "numpy" in f),
]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=512, help="steps of the 16 envs, timed and then profiled")
    parser.add_argument("--workers", type=int, default=1, help="env.workers")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.workers < 1:
        from decentral.errors import UserError

        raise UserError(f"--steps and --workers must be >= 1, got {args.steps} and {args.workers}")
    import numpy as np
    import torch

    from decentral.adapters.rsl_vec_env import JointWalkerRslEnv
    from decentral.assembly.parts import assemble
    from decentral.config import load_config

    config = load_config(REPO / "configs" / "default.yaml", [f"env.workers={args.workers}"])
    env = JointWalkerRslEnv(assemble(config).vec_env(), multi_agent=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = [torch.as_tensor(rng.uniform(-1, 1, (env.num_envs, 4)), dtype=torch.float32) for _ in range(256)]
    for i in range(64):  # warm-up
        env.step(actions[i % 256])
    start = time.perf_counter()
    for i in range(args.steps):
        env.step(actions[i % 256])
    rate = env.num_envs * args.steps / (time.perf_counter() - start)
    profile = cProfile.Profile()
    profile.enable()
    for i in range(args.steps):
        env.step(actions[i % 256])
    profile.disable()
    env.close()
    stats = pstats.Stats(profile).stats
    totals = {name: 0.0 for name, _ in PARTS} | {"rest": 0.0}
    for (file, _, function), (_, _, own, _, _) in stats.items():
        part = next((name for name, test in PARTS if test(file, function)), "rest")
        totals[part] += own
    env_steps = env.num_envs * args.steps
    profiled = sum(totals.values())
    print(f"{REPO}: {rate:,.0f} env-steps/s without the profiler ({env.num_envs} envs, env.workers={args.workers}); "
          f"{profiled / env_steps * 1e6:.1f} us per env step profiled")
    print("| part | us per env step (profiled) | share |")
    print("|---|---|---|")
    for name, seconds in totals.items():
        print(f"| {name} | {seconds / env_steps * 1e6:.1f} | {seconds / profiled:.0%} |")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/env_profile.py", lambda argv: main()))
