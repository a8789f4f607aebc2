"""Control graphs for ablations: degree-preserving rewiring and same-size random graphs.

Published work on connectome-constrained controllers compares the real wiring against both: a rewired
graph keeps every neuron's in- and out-degree (so degree effects are controlled for) and an
Erdos-Renyi graph keeps only the node and edge counts. Synapse counts travel with the edges (rewired)
or are re-dealt at random (random), so the weight distribution is the same in all three.

The functions here work on plain numpy data: one adjacency matrix, or an edge list over global node ids
with the network each node belongs to (`decentral.controller.coordination_variants` maps the walker's
wiring onto them).
"""

from __future__ import annotations

import numpy as np


def rewire_edge_list(pre: np.ndarray, post: np.ndarray, seed: int = 0, swaps_per_edge: int = 10,
                     net_of: np.ndarray | None = None, allowed: np.ndarray | None = None) -> np.ndarray:
    """Directed double-edge swaps (a->b, c->d) => (a->d, c->b) on an edge list; returns the new `post`.

    Every node keeps its in- and out-degree, and edge k keeps its source `pre[k]` (so whatever is attached to
    edge k, e.g. its synapse count, travels with it). A swap is skipped if it would create a self-loop, a
    duplicate edge, or (with `net_of` and `allowed`) an edge from network `net_of[a]` to `net_of[d]` where
    `allowed[net_of[a], net_of[d]]` is False.
    """
    rng = np.random.default_rng(seed)
    pre = np.asarray(pre).copy()
    post = np.asarray(post).copy()
    n_edges = len(pre)
    if n_edges < 2:
        return post

    def ok(src, dst) -> bool:
        return allowed is None or bool(allowed[net_of[src], net_of[dst]])

    present = set(zip(pre.tolist(), post.tolist()))
    for _ in range(swaps_per_edge * n_edges):
        i, j = rng.integers(n_edges, size=2)
        a, b, c, d = pre[i], post[i], pre[j], post[j]
        if i == j or a == d or c == b or (a, d) in present or (c, b) in present:
            continue
        if not (ok(a, d) and ok(c, b)):
            continue
        present -= {(a, b), (c, d)}
        present |= {(a, d), (c, b)}
        post[i], post[j] = d, b
    return post


def rewire_degree_preserving(adjacency: np.ndarray, seed: int = 0, swaps_per_edge: int = 10) -> np.ndarray:
    """Directed double-edge swaps on one adjacency matrix; in- and out-degrees stay the same.

    A swap is skipped if it would create a self-loop or a duplicate edge. Synapse counts travel with the
    edges (each keeps its presynaptic neuron).
    """
    pre, post = np.nonzero(adjacency)
    weights = adjacency[pre, post].copy()
    post = rewire_edge_list(pre, post, seed=seed, swaps_per_edge=swaps_per_edge)
    out = np.zeros_like(adjacency)
    out[pre, post] = weights
    return out


def random_same_density(adjacency: np.ndarray, seed: int | np.random.Generator = 0) -> np.ndarray:
    """An Erdos-Renyi G(n, m) graph with the same n and m (no self-loops), weights re-dealt at random."""
    rng = np.random.default_rng(seed)
    n = adjacency.shape[0]
    weights = adjacency[np.nonzero(adjacency)]
    off_diagonal = np.flatnonzero(~np.eye(n, dtype=bool))
    chosen = rng.choice(off_diagonal, size=len(weights), replace=False)
    out = np.zeros_like(adjacency)
    out.flat[chosen] = rng.permutation(weights)
    return out


def random_block(weights: np.ndarray, shape: tuple[int, int], rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`len(weights)` edges placed uniformly at random in a (n_src, n_dst) block between two different
    networks (no duplicates), the weights re-dealt at random. Returns (src, dst, weight) arrays."""
    n_src, n_dst = shape
    chosen = rng.choice(n_src * n_dst, size=len(weights), replace=False)
    src, dst = np.divmod(chosen, n_dst)
    return src, dst, rng.permutation(np.asarray(weights))
