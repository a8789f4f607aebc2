"""Actor gradient norm at the first PPO update, for every `brain.init`, on the default and real-excerpt configs.

    python benchmarks/init_gradients.py [--configs A.yaml B.yaml] [--inits pytorch connectome ...]
                                        [--seeds 0 1 2] [--spectral-radius R] [--set key=value ...]

Each run builds the config's controller with `run.seed = brain.seed = s`, rolls out one iteration
(num_envs x num_steps_per_env env steps) and records the actor's gradient norm before clipping at every
mini-batch of the first update (`decentral.runners.first_update`). Printed per config and init, as the median
over seeds: the first mini-batch's norm (the gradient at the initial weights), the median and the max over
the update's mini-batches; at init, the growth of a 1e-6 hidden-state perturbation over one rollout's
ticks (`decentral.brain.sensitivity`: > 1 chaotic, < 1 stable) and the joint networks' mean spectral radius
and RMS edge weight.
`--spectral-radius R` rescales every network's edge weights to spectral radius R after the init (a diagnostic
for "normalise to a target spectral radius" instead of the count-scaled schemes' mean-square rule).
A config whose connectome source is missing (the real excerpt needs ../shared) is skipped with a note.
`--set ppo.bptt_chunk_length=0` measures backpropagation through whole trajectories (where the report's
chaotic init explodes: 1e12-1e16); the config's own value is used otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.brain import INIT_SCHEMES  # noqa: E402
from decentral.brain.sensitivity import perturbation_growth  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.errors import UserError  # noqa: E402
from decentral.runners.first_update import FirstUpdateNorms, recorded_clip_norms  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402

DEFAULT_CONFIGS = [REPO / "configs" / "default.yaml", REPO / "configs" / "real_excerpt.yaml"]


def spectral_radius(net) -> float:
    return float(np.abs(np.linalg.eigvals(net.weight_matrix().detach().double().numpy())).max())


def measure(config, spectral_target: float | None) -> tuple[FirstUpdateNorms, float, float, float]:
    runner = DecentralRunner(config, None)
    with contextlib.redirect_stdout(io.StringIO()):  # the phase announcement would split the table
        runner.apply_phase(0)
    runner.alg.train_mode()
    union = runner.alg.actor.union
    if spectral_target is not None:
        with torch.no_grad():
            for net in union.nets:
                net.edge_weight.mul_(spectral_target / spectral_radius(net))
    joints = [union.nets[k] for k in runner.alg.actor.agent_net]
    rho = statistics.mean(spectral_radius(net) for net in joints)
    rms = statistics.mean(float(net.edge_weights().detach().square().mean().sqrt()) for net in joints)
    growth = perturbation_growth(union, ticks=config.ppo.num_steps_per_env)
    obs = runner.env.get_observations()
    with recorded_clip_norms(list(runner.alg.actor.parameters())) as norms:
        runner.rollout_and_update(obs)
    return FirstUpdateNorms(norms), rho, rms, growth


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", nargs="+", type=Path, default=DEFAULT_CONFIGS)
    parser.add_argument("--inits", nargs="+", default=list(INIT_SCHEMES), choices=INIT_SCHEMES)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--spectral-radius", type=float, default=None, metavar="R")
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="config override for every run")
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| config | init | first mini-batch | median | max | perturbation growth | joint nets: spectral radius "
          "| RMS weight |")
    print("|---|---|---|---|---|---|---|---|")
    for path in args.configs:
        for init in args.inits:
            rows = []
            for seed in args.seeds:
                overrides = [f"brain.init={init}", f"run.seed={seed}", f"brain.seed={seed}", "run.progress=false",
                             *args.overrides]
                try:
                    rows.append(measure(load_config(path, overrides), args.spectral_radius))
                except UserError as error:
                    print(f"| {path.name} | skipped: {error} ||||||")
                    break
            if not rows:
                break
            first, median, largest = (statistics.median(getattr(r[0], k) for r in rows) for k in ("first", "median", "max"))
            rho, rms, growth = (statistics.median(r[k] for r in rows) for k in (1, 2, 3))
            print(f"| {path.name} | {init} | {first:.3g} | {median:.3g} | {largest:.3g} | {growth:.2g} | {rho:.2f} "
                  f"| {rms:.3f} |", flush=True)
    print(f"(median over seeds {args.seeds}; norms before clipping to ppo.max_grad_norm"
          + (f"; edge weights rescaled to spectral radius {args.spectral_radius}" if args.spectral_radius else "") + ")")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/init_gradients.py", lambda argv: main()))
