"""Dense or CSR edge blocks in the training sequence pass (`LayeredCore.sequence_csr`), on one CPU thread.

    python benchmarks/sequence_blocks.py [--config configs/default.yaml] [--repeats 9]

Builds the controller of the config, then prints

- for each edge block of its BrainRNN union (R, F_0, ...): shape, density, and the time of one product with a
  (cols, 64) operand as a dense matrix and as CSR (64 sequences per tick: a chunk-8 mini-batch of 512 samples),
  and which form the sequence pass picks;
- the union's forward + backward over one such mini-batch (8 ticks x 64 sequences) with the chosen blocks, all
  dense (the pre-choice dense backend) and all CSR, interleaved; median and best of `--repeats` rounds.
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

from decentral.brain import BrainRNNUnion  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.runners.train_runner import DecentralRunner  # noqa: E402


def per_call_us(fn, number: int = 300) -> float:
    for _ in range(20):
        fn()
    start = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - start) / number * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=REPO / "configs" / "default.yaml")
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()
    torch.set_num_threads(1)
    runner = DecentralRunner(load_config(args.config, ["run.progress=false"]), None)
    union = runner.alg.actor.union
    core = union.core
    print(f"{args.config.name}: union of {len(union.nets)} nets, {core.n_nodes} nodes, {core.n_edges} edges, "
          f"{core.n_layers} layers, backend {core.backend}")

    blocks = core.materialise(union.values().detach(), dense=True)[2:-2]
    print(f"{'block':>6} {'shape':>10} {'density':>8} {'dense us':>9} {'csr us':>7}  chosen")
    for j, (block, csr) in enumerate(zip(blocks, core.sequence_csr)):
        rows, cols = block.shape
        operand, out = torch.randn(cols, 64), torch.zeros(rows, 64)
        sparse = core._csr(j, core.materialise(union.values().detach(), dense=False)[2 + j])
        dense_us = per_call_us(lambda: out.addmm_(block, operand))
        csr_us = per_call_us(lambda: out.addmm_(sparse, operand))
        name = "R" if j == 0 else f"F_{j - 1}"
        print(f"{name:>6} {rows:>4} x {cols:<4} {int((block != 0).sum()) / block.numel():8.3f} {dense_us:9.1f} "
              f"{csr_us:7.1f}  {'csr' if csr else 'dense'}")

    chosen = list(core.sequence_csr)
    settings = {"chosen": chosen, "all dense": [False] * len(chosen), "all csr": [True] * len(chosen)}
    T, B = 8, 64
    xs = [torch.randn(T, B, k) for k in union.n_inputs]
    h0 = torch.zeros(B, core.n_nodes)
    copy = BrainRNNUnion.from_wiring(union.wiring())
    copy.load_state_dict(union.state_dict())
    copy.core.use_fused = False  # the block layout is a choice of the pure-PyTorch pass; the fused tick has none

    def forward_backward():
        ys, _ = copy.forward_sequence(xs, h0)
        sum(y.sum() for y in ys).backward()

    times: dict[str, list[float]] = {name: [] for name in settings}
    for _ in range(args.repeats):
        for name, csr in settings.items():
            copy.core.sequence_csr = csr
            times[name].append(per_call_us(forward_backward, number=20) / 1e3)
    print(f"union forward + backward, {T} ticks x {B} sequences:")
    for name, values in times.items():
        print(f"  {name:>9}: median {statistics.median(values):.2f} ms, best {min(values):.2f} ms")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/sequence_blocks.py", lambda argv: main()))
