"""Training-loop throughput: env-steps/s of rollout + update, decentral default vs the MLP baseline.

    python benchmarks/train_throughput.py [--iterations 8] [--threads 1] [--chunks 0,16] [--config YAML ...]

All runners are built first, then their iterations are interleaved (A, B, C, A, B, C, ...) so that machine
noise hits all alike; the first iteration of each is a warm-up. The decentral controller runs once per
`--chunks` entry (`ppo.bptt_chunk_length`; 0 = whole trajectories, the pre-chunking update), and each
`--config` file once (at the first `--chunks` value). Prints, per
runner, the median env-steps/s and the median seconds per iteration of collection and of the update, and
each decentral setting's ratio to the MLP baseline (target >= 0.8x, aim 0.9x).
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
    obs, _, collect, elapsed = runner.rollout_and_update(obs)
    steps = runner.env.num_envs * runner.cfg["num_steps_per_env"]
    return obs, {"rate": steps / elapsed, "collect": collect, "update": elapsed - collect}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--chunks", default="0,16", help="comma-separated ppo.bptt_chunk_length values to time")
    parser.add_argument("--config", dest="configs", action="append", default=[], metavar="YAML",
                        help="also time this config (at the first --chunks value), e.g. configs/large_selection.yaml")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="override applied to every config (e.g. ppo.num_steps_per_env=64)")
    args = parser.parse_args()
    overrides = [f"run.torch_threads={args.threads}", "run.progress=false", *args.overrides]
    setups = {f"decentral chunk={c}": (REPO / "configs" / "default.yaml", [f"ppo.bptt_chunk_length={c}"])
              for c in (int(x) for x in args.chunks.split(","))}
    first_chunk = int(args.chunks.split(",")[0])
    for path in map(Path, args.configs):
        setups[f"{path.stem} chunk={first_chunk}"] = (path, [f"ppo.bptt_chunk_length={first_chunk}"])
    setups["mlp_baseline"] = (REPO / "configs" / "mlp_baseline.yaml", [])
    runners, obs, samples = {}, {}, {name: [] for name in setups}
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, (path, extra)) in enumerate(setups.items()):
            start = time.perf_counter()
            runners[name] = DecentralRunner(load_config(path, overrides + extra), Path(tmp) / str(i))
            runners[name].alg.train_mode()
            runners[name].apply_phase(10**9)  # the last phase: every agent learns, as in most of a run
            obs[name] = runners[name].env.get_observations()
            print(f"{name}: built in {time.perf_counter() - start:.2f} s; "
                  f"{runners[name].env.num_envs} envs x {runners[name].cfg['num_steps_per_env']} steps/iteration")
        for it in range(args.iterations + 1):
            for name, runner in runners.items():
                obs[name], sample = one_iteration(runner, obs[name])
                if it > 0:
                    samples[name].append(sample)
    med = {name: {k: statistics.median(s[k] for s in ss) for k in ("rate", "collect", "update")}
           for name, ss in samples.items()}
    for name, m in med.items():
        rates = ", ".join(f"{s['rate']:.0f}" for s in samples[name])
        print(f"{name:>20}: median {m['rate']:6.0f} env-steps/s | per iteration: collect {m['collect']:.3f} s, "
              f"update {m['update']:.3f} s  (steps/s per iteration: {rates})")
    for name in setups:
        if name != "mlp_baseline":
            print(f"ratio {name} / mlp_baseline: {med[name]['rate'] / med['mlp_baseline']['rate']:.2f}x "
                  f"(target >= 0.8x, aim 0.9x)")


if __name__ == "__main__":
    main()
