"""Training-loop throughput: env-steps/s of rollout + update, decentral default vs the MLP baseline.

    python benchmarks/train_throughput.py [--iterations 8] [--threads 1] [--chunks 0,16] [--config YAML ...]
                                          [--pure] [--no-env-only]

All runners are built first, then their iterations are interleaved (A, B, C, A, B, C, ...) so that machine
noise hits all alike; the first iteration of each is a warm-up. The decentral controller runs at the default
config's own `ppo.bptt_chunk_length` (so its ratio is the one a user gets), or once per `--chunks` entry
(0 = whole trajectories), and each `--config` file once (at its own setting, or the first `--chunks` value).
`--pure` also times each decentral setting on the pure-PyTorch tick (`LayeredCore.use_fused = False`, as
with DECENTRAL_FUSED=0), interleaved with the rest. "env only" steps the default config's vector env with uniform
random actions, the same env-steps per iteration: the physical limit of the loop, which each runner's
"share of env only" is measured against. Prints, per
runner, the median env-steps/s and the median seconds per iteration of collection and of the update, the
collection split into the policy's `act`, the environment's `step` and the rest, with the episodes that ended
(a fallen walker's reset rebuilds its terrain, so a policy that falls more pays more environment time), and
each decentral setting's ratio to the MLP baseline (target >= 1.0x, issue 39).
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

import numpy as np  # noqa: E402

from decentral.brain.core import LayeredCore  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402


class CollectionSplit:
    """Times the policy's `act` and the environment's `step` inside the runner's own loop (wrapped in place), and
    counts episode ends: the rest of the collection is bookkeeping (storage, time-out bootstrap, returns)."""

    def __init__(self, runner: DecentralRunner) -> None:
        self.act_s = self.env_s = 0.0
        self.episode_ends = 0
        act, step = runner.alg.act, runner.env.step

        def timed_act(obs):
            start = time.perf_counter()
            actions = act(obs)
            self.act_s += time.perf_counter() - start
            return actions

        def timed_step(actions):
            start = time.perf_counter()
            out = step(actions)
            self.env_s += time.perf_counter() - start
            self.episode_ends += int(out[2].sum())
            return out

        runner.alg.act, runner.env.step = timed_act, timed_step

    def take(self) -> dict:
        out = {"act": self.act_s, "env": self.env_s, "ends": self.episode_ends}
        self.act_s = self.env_s = 0.0
        self.episode_ends = 0
        return out


def one_iteration(runner: DecentralRunner, split: CollectionSplit, obs):
    obs, _, collect, elapsed = runner.rollout_and_update(obs)
    steps = runner.env.num_envs * runner.cfg["num_steps_per_env"]
    parts = split.take()
    return obs, {"rate": steps / elapsed, "collect": collect, "update": elapsed - collect, "act": parts["act"],
                 "env": parts["env"], "other": collect - parts["act"] - parts["env"], "ends": parts["ends"]}


class EnvOnly:
    """The default config's vector env stepped with uniform random actions: the loop's physical limit."""

    def __init__(self, runner: DecentralRunner) -> None:
        self.env, self.steps = runner.env, runner.cfg["num_steps_per_env"]
        self.rng = np.random.default_rng(0)

    def iteration(self) -> dict:
        import torch

        shape = (self.env.num_envs, self.env.num_actions)
        start = time.perf_counter()
        for _ in range(self.steps):
            self.env.step(torch.as_tensor(self.rng.uniform(-1, 1, shape), dtype=torch.float32))
        elapsed = time.perf_counter() - start
        rate = self.env.num_envs * self.steps / elapsed
        return {"rate": rate, "collect": elapsed, "update": 0.0, "act": 0.0, "env": elapsed, "other": 0.0,
                "ends": 0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=8)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--chunks", default=None,
                        help="comma-separated ppo.bptt_chunk_length values to time (default: each config's own)")
    parser.add_argument("--pure", action="store_true",
                        help="also time each decentral setting on the pure-PyTorch tick (no fused kernel)")
    parser.add_argument("--no-env-only", dest="env_only", action="store_false",
                        help="leave out the env-only contender")
    parser.add_argument("--config", dest="configs", action="append", default=[], metavar="YAML",
                        help="also time this config (at the first --chunks value), e.g. configs/large_selection.yaml")
    parser.add_argument("--workers", type=int, default=None, metavar="W",
                        help="also time the default decentral config, the MLP baseline and env only with env.workers=W "
                             "(the envs split into W shares: this process steps the first while W - 1 worker "
                             "processes step the others)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="override applied to every config (e.g. ppo.num_steps_per_env=64)")
    args = parser.parse_args()
    overrides = [f"run.torch_threads={args.threads}", "run.progress=false", *args.overrides]
    default = REPO / "configs" / "default.yaml"
    chunks = [None] if args.chunks is None else [int(x) for x in args.chunks.split(",")]

    def chunk_args(c):
        return [] if c is None else [f"ppo.bptt_chunk_length={c}"]

    def label(stem, path, c):
        own = load_config(path, overrides).ppo.bptt_chunk_length
        return f"{stem} chunk={own if c is None else c}"

    setups = {label("decentral", default, c): (default, chunk_args(c), True) for c in chunks}
    for path in map(Path, args.configs):
        setups[label(path.stem, path, chunks[0])] = (path, chunk_args(chunks[0]), True)
    if args.pure:
        setups.update({f"pure-PyTorch {name}": (path, extra, False) for name, (path, extra, _) in list(setups.items())})
    setups["mlp_baseline"] = (REPO / "configs" / "mlp_baseline.yaml", [], True)
    if args.workers is not None:
        if args.workers < 1:
            from decentral.errors import UserError

            raise UserError(f"--workers must be >= 1, got {args.workers}")
        workers = [f"env.workers={args.workers}"]
        setups[f"decentral workers={args.workers}"] = (default, workers, True)
        setups[f"mlp_baseline workers={args.workers}"] = (REPO / "configs" / "mlp_baseline.yaml", workers, True)
    runners, splits, obs, samples = {}, {}, {}, {name: [] for name in setups}
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, (path, extra, use_fused)) in enumerate(setups.items()):
            start = time.perf_counter()
            runners[name] = DecentralRunner(load_config(path, overrides + extra), Path(tmp) / str(i))
            for module in runners[name].alg.actor.modules():
                if isinstance(module, LayeredCore):
                    module.use_fused = use_fused
            runners[name].alg.train_mode()
            runners[name].apply_phase(10**9)  # the last phase: every agent learns, as in most of a run
            splits[name] = CollectionSplit(runners[name])
            obs[name] = runners[name].env.get_observations()
            print(f"{name}: built in {time.perf_counter() - start:.2f} s; "
                  f"{runners[name].env.num_envs} envs x {runners[name].cfg['num_steps_per_env']} steps/iteration")
        env_only = {}
        if args.env_only:
            env_only["env only"] = EnvOnly(DecentralRunner(load_config(default, overrides), Path(tmp) / "env"))
            if args.workers is not None:
                env_only[f"env only workers={args.workers}"] = EnvOnly(DecentralRunner(
                    load_config(default, overrides + [f"env.workers={args.workers}"]), Path(tmp) / "env_w"))
            samples.update({name: [] for name in env_only})
        for it in range(args.iterations + 1):
            for name, runner in runners.items():
                obs[name], sample = one_iteration(runner, splits[name], obs[name])
                if it > 0:
                    samples[name].append(sample)
            for name, contender in env_only.items():
                sample = contender.iteration()
                if it > 0:
                    samples[name].append(sample)
    keys = ("rate", "collect", "update", "act", "env", "other", "ends")
    med = {name: {k: statistics.median(s[k] for s in ss) for k in keys} for name, ss in samples.items()}
    for name, m in med.items():
        rates = ", ".join(f"{s['rate']:.0f}" for s in samples[name])
        print(f"{name:>20}: median {m['rate']:6.0f} env-steps/s | per iteration: collect {m['collect']:.3f} s, "
              f"update {m['update']:.3f} s  (steps/s per iteration: {rates})")
    print("collection split, median s per iteration: policy act | env step | the rest (storage, bootstrap); "
          "episodes ended per iteration")
    for name, m in med.items():
        print(f"{name:>20}: act {m['act']:.3f} | env {m['env']:.3f} | rest {m['other']:.3f}; "
              f"{m['ends']:.0f} episode ends")
    for name in setups:
        if not name.startswith("mlp_baseline"):
            print(f"ratio {name} / mlp_baseline: {med[name]['rate'] / med['mlp_baseline']['rate']:.2f}x "
                  f"(target >= 1.0x)")
    if args.workers is not None:
        w = args.workers
        for name in ("decentral", "mlp_baseline", "env only"):
            one = next(n for n in med if n == name or n.startswith(f"{name} chunk="))
            print(f"ratio {name} workers={w} / workers=1: {med[f'{name} workers={w}']['rate'] / med[one]['rate']:.2f}x")
    if "env only" in med:
        for name in setups:
            print(f"share of env only, {name}: {med[name]['rate'] / med['env only']['rate']:.2f}")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/train_throughput.py", lambda argv: main()))
