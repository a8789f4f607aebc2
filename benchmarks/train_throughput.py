"""Training-loop throughput: env-steps/s of rollout + update, decentral default vs the MLP baseline.

    python benchmarks/train_throughput.py [--iterations 6] [--threads 1]

Both runners are built first, then their iterations are interleaved (A, B, A, B, ...) so that machine
noise hits both alike; the first iteration of each is a warm-up. Prints the median steps/s of each and
their ratio (target: decentral >= 0.6x the MLP baseline; measured reference for the MLP: ~2,400).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.config import load_config  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402


def one_iteration(runner: DecentralRunner, obs):
    obs, _, _, elapsed = runner.rollout_and_update(obs)
    return obs, runner.env.num_envs * runner.cfg["num_steps_per_env"] / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="override applied to both configs (e.g. ppo.num_steps_per_env=64)")
    args = parser.parse_args()
    overrides = [f"run.torch_threads={args.threads}", "run.progress=false", *args.overrides]
    configs = {"decentral": REPO / "configs" / "default.yaml", "mlp_baseline": REPO / "configs" / "mlp_baseline.yaml"}
    runners, obs, rates = {}, {}, {name: [] for name in configs}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in configs.items():
            start = time.perf_counter()
            runners[name] = DecentralRunner(load_config(path, overrides), Path(tmp) / name)
            runners[name].alg.train_mode()
            obs[name] = runners[name].env.get_observations()
            print(f"{name}: built in {time.perf_counter() - start:.2f} s; "
                  f"{runners[name].env.num_envs} envs x {runners[name].cfg['num_steps_per_env']} steps/iteration")
        for it in range(args.iterations + 1):
            for name, runner in runners.items():
                obs[name], rate = one_iteration(runner, obs[name])
                if it > 0:
                    rates[name].append(rate)
    med = {name: statistics.median(r) for name, r in rates.items()}
    for name, r in rates.items():
        print(f"{name:>13}: median {med[name]:7.0f} env-steps/s  (iterations: {', '.join(f'{x:.0f}' for x in r)})")
    print(f"ratio decentral / mlp_baseline: {med['decentral'] / med['mlp_baseline']:.2f}x  (target >= 0.6x, aim 0.8x)")


if __name__ == "__main__":
    main()
