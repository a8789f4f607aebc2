"""Control graphs for ablations: degree-preserving rewiring and same-size random graphs.

Published work on connectome-constrained controllers compares the real wiring against both: a rewired
graph keeps every neuron's in- and out-degree (so degree effects are controlled for) and an
Erdos-Renyi graph keeps only the node and edge counts. Synapse counts travel with the edges (rewired)
or are re-dealt at random (random), so the weight distribution is the same in all three.
"""

from __future__ import annotations

import numpy as np


def rewire_degree_preserving(adjacency: np.ndarray, seed: int = 0, swaps_per_edge: int = 10) -> np.ndarray:
    """Directed double-edge swaps (a->b, c->d) => (a->d, c->b); in- and out-degrees stay the same.

    A swap is skipped if it would create a self-loop or a duplicate edge.
    """
    rng = np.random.default_rng(seed)
    pre, post = np.nonzero(adjacency)
    weights = adjacency[pre, post].copy()
    n_edges = len(pre)
    if n_edges < 2:
        return adjacency.copy()
    present = set(zip(pre.tolist(), post.tolist()))
    for _ in range(swaps_per_edge * n_edges):
        i, j = rng.integers(n_edges, size=2)
        a, b, c, d = pre[i], post[i], pre[j], post[j]
        if i == j or a == d or c == b or (a, d) in present or (c, b) in present:
            continue
        present -= {(a, b), (c, d)}
        present |= {(a, d), (c, b)}
        post[i], post[j] = d, b
    out = np.zeros_like(adjacency)
    out[pre, post] = weights
    return out


def random_same_density(adjacency: np.ndarray, seed: int = 0) -> np.ndarray:
    """An Erdos-Renyi G(n, m) graph with the same n and m (no self-loops), weights re-dealt at random."""
    rng = np.random.default_rng(seed)
    n = adjacency.shape[0]
    weights = adjacency[np.nonzero(adjacency)]
    off_diagonal = np.flatnonzero(~np.eye(n, dtype=bool))
    chosen = rng.choice(off_diagonal, size=len(weights), replace=False)
    out = np.zeros_like(adjacency)
    out.flat[chosen] = rng.permutation(weights)
    return out
