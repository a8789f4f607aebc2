"""Speed of `decentral.brain.BrainRNN` on one CPU thread (issue 4).

Builds the network from the real 143-neuron MANC excerpt (read directly from ../shared with pandas, skipped
when absent) and from a synthetic random graph of the size of the 1,101-neuron leg neuropil graph, then
prints, for each:

- construction time (layering + index compilation + initialisation);
- no-grad forward calls/s at batch 1, 16 and 64 (one call = one tick, the state carried along);
- forward+backward time of a 32-tick sequence at batch 16, with `forward_sequence` (how PPO should train)
  and with a Python loop of 32 `forward` calls;

and, for a 4-joint + coordination union, one union tick against the five nets called one by one.
Timings are the best of several repeats (the machine may be shared), with the median alongside.

Usage: python benchmarks/brainrnn_speed.py [--connectome DIR] [--repeats 5] [--backend auto]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from decentral.brain import BrainRNN, BrainRNNUnion

REPO = Path(__file__).resolve().parents[1]
DEFAULT_CONNECTOME = REPO.parent / "shared" / "connectome" / "manc_t1l_standard_leg"

# The report's own implementation, 1 thread, batch 16 (numbers from the issue).
REFERENCE = {
    "real": {"calls": (440, 440), "fb_ms": (80, 100)},
    "synthetic": {"calls": (100, 140), "fb_ms": (280, 440)},
}


def load_real(directory: Path):
    """Adjacency (rows = presynaptic, bodyId order), motor flags and transmitters, via the project's loader."""
    from decentral.connectome import load_connectome

    connectome = load_connectome(directory)
    neurons = connectome.neurons.sort_values("bodyId")
    ids = neurons["bodyId"].to_numpy()
    return connectome.adjacency(ids), neurons["is_motor"].to_numpy(bool), neurons["transmitter"].tolist()


def synthetic_graph(n_nodes: int, n_edges: int, seed: int = 0) -> np.ndarray:
    """Random directed graph without self-loops; synapse counts round(exp(N(0.166, 1.728))), kept if >= 5.

    The lognormal parameters are the discrete-truncated fit to the real 1,101-neuron graph (STATS.md).
    """
    rng = np.random.default_rng(seed)
    flat = rng.choice(n_nodes * (n_nodes - 1), size=n_edges, replace=False)
    src = flat // (n_nodes - 1)
    dst = flat % (n_nodes - 1)
    dst = dst + (dst >= src)  # skip the diagonal
    counts = np.zeros(0)
    while counts.size < n_edges:
        draw = np.rint(np.exp(rng.normal(0.166, 1.728, size=4 * n_edges)))
        counts = np.concatenate([counts, draw[draw >= 5]])
    adjacency = np.zeros((n_nodes, n_nodes))
    adjacency[src, dst] = counts[:n_edges]
    return adjacency


def timed(fn, repeats: int, number: int) -> tuple[float, float]:
    """(best, median) seconds per call of `fn` over `repeats` runs of `number` calls, after a warm-up."""
    for _ in range(max(2, number // 10)):
        fn()
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number)
    return min(runs), statistics.median(runs)


def forward_rate(net: BrainRNN, batch: int, repeats: int, seconds: float = 0.5) -> tuple[float, float]:
    x = torch.randn(batch, net.n_inputs)
    state = {"h": net.initial_state(batch)}

    def call():
        _, state["h"] = net(x, state["h"])

    with torch.no_grad():
        t0 = time.perf_counter()
        for _ in range(20):
            call()
        per_call = (time.perf_counter() - t0) / 20
        best, median = timed(call, repeats, max(10, int(seconds / per_call)))
    return 1.0 / best, 1.0 / median


def forward_backward_ms(net: BrainRNN, repeats: int, steps: int = 32, batch: int = 16,
                        sequence: bool = True) -> tuple[float, float]:
    xs = torch.randn(steps, batch, net.n_inputs)
    h0 = net.initial_state(batch)

    def call():
        net.zero_grad(set_to_none=True)
        if sequence:
            ys, _ = net.forward_sequence(xs, h0)
        else:
            h, out = h0, []
            for t in range(steps):
                y, h = net(xs[t], h)
                out.append(y)
            ys = torch.stack(out)
        ys.square().mean().backward()

    best, median = timed(call, repeats, 3)
    return best * 1e3, median * 1e3


def _span(bounds: tuple[float, float]) -> str:
    return f"{bounds[0]}" if bounds[0] == bounds[1] else f"{bounds[0]}-{bounds[1]}"


def speedup(value: float, reference: tuple[float, float], higher_is_better: bool) -> str:
    lo, hi = reference
    a, b = (value / hi, value / lo) if higher_is_better else (lo / value, hi / value)
    return f"{a:.0f}x" if lo == hi else f"{a:.0f}-{b:.0f}x"


def bench_graph(label: str, key: str, build, repeats: int) -> None:
    t0 = time.perf_counter()
    net = build()
    construction = time.perf_counter() - t0
    print(f"\n== {label}: {net.n_nodes} nodes, {net.n_edges} edges, {net.n_layers} layers, "
          f"backend {net.core.backend}")
    print(f"construction: {construction * 1e3:.0f} ms")
    ref = REFERENCE[key]
    for batch in (1, 16, 64):
        best, median = forward_rate(net, batch, repeats)
        note = (f"   (reference {_span(ref['calls'])}/s at batch 16: {speedup(best, ref['calls'], True)})"
                if batch == 16 else "")
        print(f"no-grad forward, batch {batch:2d}: {best:8.0f} calls/s (median {median:.0f}){note}")
    for sequence, what in ((True, "forward_sequence"), (False, "32 x forward()  ")):
        best, median = forward_backward_ms(net, repeats, sequence=sequence)
        print(f"32-step forward+backward, batch 16, {what}: {best:7.1f} ms (median {median:.1f})   "
              f"(reference {_span(ref['fb_ms'])} ms: {speedup(best, ref['fb_ms'], False)})")


def bench_union(adjacency, is_motor, repeats: int, backend: str) -> None:
    """Four joint nets on the real graph plus a 60-node coordination net, with delayed edges both ways."""
    rng = np.random.default_rng(1)
    coordination = synthetic_graph(60, 360, seed=2)
    nets = [BrainRNN(adjacency, n_inputs=6, n_outputs=1, is_motor=is_motor, seed=k, name=f"joint{k}",
                     backend="dense") for k in range(4)]
    nets.append(BrainRNN(coordination, n_inputs=0, n_outputs=0, seed=4, name="coordination", backend="dense"))
    delayed = set()
    for k in range(4):
        while len(delayed) < 40 * (k + 1):
            if rng.random() < 0.5:
                delayed.add((k, int(rng.integers(adjacency.shape[0])), 4, int(rng.integers(60)), 10.0))
            else:
                delayed.add((4, int(rng.integers(60)), k, int(rng.integers(adjacency.shape[0])), 10.0))
    union = BrainRNNUnion(nets, sorted(delayed), backend=backend)
    print(f"\n== union of 4 joint nets + coordination: {union.hidden_size} nodes, {len(delayed)} delayed edges, "
          f"{union.core.n_layers} layers, backend {union.core.backend}")
    batch = 16
    xs = [torch.randn(batch, net.n_inputs) for net in nets]
    state = {"h": union.initial_state(batch)}

    def one_pass():
        _, state["h"] = union(xs, state["h"])

    hs = [net.initial_state(batch) for net in nets]

    def one_by_one():  # without the delayed edges, which the separate nets cannot express
        for k, net in enumerate(nets):
            _, hs[k] = net(xs[k], hs[k])

    with torch.no_grad():
        union_best, _ = timed(one_pass, repeats, 300)
        separate_best, _ = timed(one_by_one, repeats, 100)
    print(f"no-grad tick, batch 16: union {1 / union_best:.0f} ticks/s, five nets one by one "
          f"{1 / separate_best:.0f} ticks/s")
    xseq = [torch.randn(32, batch, net.n_inputs) for net in nets]
    h0 = union.initial_state(batch)

    def train():
        union.zero_grad(set_to_none=True)
        ys, _ = union.forward_sequence(xseq, h0)
        sum(y.square().mean() for y in ys[:4]).backward()

    best, median = timed(train, repeats, 3)
    print(f"32-step forward+backward, batch 16, forward_sequence: {best * 1e3:.1f} ms (median {median * 1e3:.1f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--connectome", type=Path, default=DEFAULT_CONNECTOME,
                        help="directory with neurons.csv and connections.csv (default: ../shared excerpt)")
    parser.add_argument("--synthetic-nodes", type=int, default=1101)
    parser.add_argument("--synthetic-edges", type=int, default=37026)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--backend", default="auto", choices=("auto", "dense", "sparse"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread; best of {args.repeats} repeats")

    real = None
    if (args.connectome / "connections.csv").is_file():
        real = load_real(args.connectome)
        adjacency, is_motor, transmitters = real
        bench_graph("real MANC excerpt (manc_t1l_standard_leg)", "real",
                    lambda: BrainRNN(adjacency, n_inputs=24, n_outputs=4, is_motor=is_motor,
                                     transmitters=transmitters, backend=args.backend), args.repeats)
    else:
        print(f"\n== real excerpt skipped: {args.connectome} not found")

    synthetic = synthetic_graph(args.synthetic_nodes, args.synthetic_edges)
    bench_graph(f"synthetic random graph ({args.synthetic_nodes} nodes, lognormal synapse counts)", "synthetic",
                lambda: BrainRNN(synthetic, n_inputs=24, n_outputs=4, backend=args.backend), args.repeats)

    if real is not None:
        bench_union(real[0], real[1], args.repeats, args.backend)


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/brainrnn_speed.py", lambda argv: main()))
