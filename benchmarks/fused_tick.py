"""The BrainRNN tick alone: fused C++ kernel against the pure-PyTorch path, interleaved, one torch thread.

    python benchmarks/fused_tick.py [--config YAML ...] [--rounds 7]

For each config's union (default: configs/default.yaml; e.g. also configs/large_selection.yaml), times
- one rollout tick (`union(xs, h)` under inference mode, 16 envs) and
- one training mini-batch of the update (`forward_sequence` + backward, 8 ticks x 64 sequences),
with `LayeredCore.use_fused` on and off in alternation, and prints the medians over `--rounds` and their ratio.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.brain import fused  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402


def timers(config: Path):
    runner = DecentralRunner(load_config(config, ["run.progress=false"]), None)
    union = runner.alg.actor.union
    union.requires_grad_(True)
    gen = torch.Generator().manual_seed(0)
    xs = [torch.randn(8, 64, k, generator=gen) for k in union.n_inputs]
    h0 = union.initial_state(64, gen)
    x = [torch.randn(16, k, generator=gen) for k in union.n_inputs]
    h = union.initial_state(16, gen)

    def minibatch(use: bool, repeats: int = 5) -> float:
        union.core.use_fused = use
        start = time.perf_counter()
        for _ in range(repeats):
            ys, h_T = union.forward_sequence(xs, h0)
            (torch.cat(ys, -1).square().sum() + h_T.sum()).backward()
        return (time.perf_counter() - start) / repeats

    def tick(use: bool, repeats: int = 200) -> float:
        union.core.use_fused = use
        with torch.inference_mode():
            start = time.perf_counter()
            for _ in range(repeats):
                union(x, h)
            return (time.perf_counter() - start) / repeats

    return union, minibatch, tick


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", dest="configs", action="append", default=[], metavar="YAML")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if not fused.available():
        sys.exit(f"the fused kernel is not available: {fused.failure() or 'switched off (DECENTRAL_FUSED=0)'}")
    for config in args.configs or [str(REPO / "configs" / "default.yaml")]:
        union, minibatch, tick = timers(Path(config))
        samples = {key: [] for key in ("batch pure", "batch fused", "tick pure", "tick fused")}
        for use in (False, True):  # warm-up: TorchScript compilation, traces, the kernel plan
            minibatch(use, 1), tick(use, 5)
        for _ in range(args.rounds):
            for use, name in ((False, "pure"), (True, "fused")):
                samples[f"batch {name}"].append(minibatch(use))
                samples[f"tick {name}"].append(tick(use))
        med = {key: statistics.median(v) for key, v in samples.items()}
        print(f"{Path(config).name}: union of {union.core.n_nodes} nodes, {union.core.n_edges} edges, "
              f"{union.core.n_layers} layers, {union.core.backend} backend")
        print(f"  training mini-batch (8 ticks x 64, forward + backward): pure-PyTorch {med['batch pure'] * 1e3:.2f} ms, "
              f"fused {med['batch fused'] * 1e3:.2f} ms, ratio {med['batch fused'] / med['batch pure']:.2f}")
        print(f"  rollout tick (16 envs, no autograd): pure-PyTorch {med['tick pure'] * 1e6:.0f} us, "
              f"fused {med['tick fused'] * 1e6:.0f} us, ratio {med['tick fused'] / med['tick pure']:.2f}")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/fused_tick.py", lambda argv: main()))
