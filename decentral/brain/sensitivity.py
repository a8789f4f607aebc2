"""Is a network chaotic at initialisation? How much a tiny hidden-state perturbation grows over a rollout."""

from __future__ import annotations

import torch

from decentral.brain.union import BrainRNNUnion


def perturbation_growth(union: BrainRNNUnion, ticks: int = 128, batch: int = 16, eps: float = 1e-6,
                        seed: int = 0) -> float:
    """|h_T - h'_T| / |h_0 - h'_0| for two runs on the same random inputs from states `eps` apart.

    > 1: the perturbation grows (chaotic; with tanh it saturates near 1 / eps once the runs decorrelate);
    < 1: it dies out. 0 means the two runs became identical in the union's float precision.
    """
    gen = torch.Generator().manual_seed(seed)
    like = union.delayed_weight
    xs = [torch.randn(ticks, batch, n, generator=gen, dtype=torch.float64).to(like) for n in union.n_inputs]
    h = union.initial_state(batch, gen).to(like)
    delta = (eps * torch.randn(batch, union.hidden_size, generator=gen, dtype=torch.float64)).to(like)
    a, b = h, h + delta
    with torch.no_grad():
        for t in range(ticks):
            step = [x[t] for x in xs]
            _, a = union(step, a)
            _, b = union(step, b)
    return float((a - b).norm() / delta.norm())
