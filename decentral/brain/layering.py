"""Layering of a connectome graph: a proper colouring of its undirected version.

A BrainRNN evaluates its nodes layer by layer inside one tick, so a layer must hold no edge between two of
its nodes: otherwise it would not be clear whether such an edge carries the current or the previous tick's
value. Any proper colouring of the undirected graph gives such layers; finding the smallest one is NP-hard,
so we use networkx's greedy colouring (largest_first by default, as the report did: with networkx 3.6.1 it
reproduces the seed's 11 colour layers of the real standard-leg graph exactly).

Motor neurons are the readout, so they may be placed after every other layer (``motor_last``): they then see
the current tick of all interneurons. The report forced them into a single last layer even though a few motor
neurons synapse onto each other (7 MN->MN edges in the standard-leg graph); here the motor subgraph is coloured
on its own and its colour classes become the last layer(s), usually one or two, so the "no edge inside a layer"
invariant always holds.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from decentral.registries import registry

#: networkx greedy-colouring strategies accepted by `color_layers`.
COLORING_STRATEGIES = (
    "largest_first",
    "smallest_last",
    "random_sequential",
    "independent_set",
    "connected_sequential_bfs",
    "connected_sequential_dfs",
    "saturation_largest_first",
)
registry("brain.coloring").register_names(COLORING_STRATEGIES)  # the names `brain.coloring` accepts


def _colour_classes(adjacency: np.ndarray, nodes: np.ndarray, strategy: str, seed: int) -> list[np.ndarray]:
    """Greedy colour classes of the undirected subgraph induced by `nodes` (full-matrix indices, ascending)."""
    if len(nodes) == 0:
        return []
    sub = adjacency[np.ix_(nodes, nodes)]
    rows, cols = np.nonzero(sub)
    keep = rows != cols  # a self-loop is a recurrent edge of the node itself, not a colouring constraint
    graph = nx.Graph()
    # Nodes are added in index order so that ties in the degree ordering break the same way as
    # networkx.from_numpy_array does (this is what makes the seed's layers reproducible).
    graph.add_nodes_from(range(len(nodes)))
    graph.add_edges_from(zip(rows[keep].tolist(), cols[keep].tolist()))
    if strategy == "random_sequential":
        # networkx would draw the order from the global RNG; use a seeded order so layers are reproducible.
        rng = np.random.default_rng(seed)
        order = [int(v) for v in rng.permutation(len(nodes))]
        colouring = nx.greedy_color(graph, strategy=lambda g, colours: order)
    else:
        colouring = nx.greedy_color(graph, strategy=strategy)
    n_colours = max(colouring.values()) + 1
    colour = np.array([colouring[v] for v in range(len(nodes))])
    return [nodes[colour == c] for c in range(n_colours)]


def color_layers(
    adjacency: np.ndarray,
    is_motor: np.ndarray | None = None,
    *,
    motor_last: bool = True,
    strategy: str = "largest_first",
    seed: int = 0,
) -> list[np.ndarray]:
    """Split the nodes of a directed graph into layers that hold no edge, by greedy graph colouring.

    Args:
        adjacency: (n, n) synapse counts, rows = presynaptic; any nonzero entry is an edge. Direction is
            ignored for the colouring.
        is_motor: optional (n,) bools. With ``motor_last`` the motor nodes are coloured separately and their
            colour classes are appended after all other layers.
        motor_last: see above; ignored when `is_motor` is None or has no True entry.
        strategy: a networkx greedy-colouring strategy (`COLORING_STRATEGIES`).
        seed: only used by ``random_sequential``.

    Returns:
        A list of int64 arrays of node indices (full-matrix indices, ascending in each layer). Every node is
        in exactly one layer, colour 0 first.
    """
    adjacency = np.asarray(adjacency)
    if adjacency.ndim != 2 or adjacency.shape[0] != adjacency.shape[1]:
        raise ValueError(f"adjacency must be a square matrix, got shape {adjacency.shape}")
    if strategy not in COLORING_STRATEGIES:
        raise ValueError(f"unknown colouring strategy {strategy!r}; expected one of {COLORING_STRATEGIES}")
    n = adjacency.shape[0]
    all_nodes = np.arange(n, dtype=np.int64)
    if is_motor is None or not motor_last:
        return _colour_classes(adjacency, all_nodes, strategy, seed)
    is_motor = np.asarray(is_motor, dtype=bool)
    if is_motor.shape != (n,):
        raise ValueError(f"is_motor must have shape ({n},), got {is_motor.shape}")
    inter = _colour_classes(adjacency, all_nodes[~is_motor], strategy, seed)
    motor = _colour_classes(adjacency, all_nodes[is_motor], strategy, seed)
    return inter + motor


def validate_layers(layers: list, adjacency: np.ndarray) -> list[np.ndarray]:
    """Check that `layers` partitions the nodes of `adjacency` and that no layer holds an edge.

    Self-loops are allowed (they are recurrent: a node reads its own previous-tick value). Returns the layers
    as sorted int64 arrays; raises ValueError with the offending nodes otherwise.
    """
    n = adjacency.shape[0]
    out = [np.sort(np.asarray(layer, dtype=np.int64).reshape(-1)) for layer in layers]
    if any(len(layer) == 0 for layer in out):
        raise ValueError("a layer is empty")
    flat = np.concatenate(out) if out else np.zeros(0, dtype=np.int64)
    if flat.size and (flat.min() < 0 or flat.max() >= n):
        raise ValueError(f"layer node indices must lie in [0, {n})")
    counts = np.bincount(flat, minlength=n)
    if (counts != 1).any():
        missing = np.flatnonzero(counts == 0)[:10].tolist()
        repeated = np.flatnonzero(counts > 1)[:10].tolist()
        raise ValueError(f"every node must be in exactly one layer; missing {missing}, repeated {repeated}")
    layer_of = np.empty(n, dtype=np.int64)
    for k, layer in enumerate(out):
        layer_of[layer] = k
    src, dst = np.nonzero(adjacency)
    bad = (layer_of[src] == layer_of[dst]) & (src != dst)
    if bad.any():
        pairs = list(zip(src[bad][:5].tolist(), dst[bad][:5].tolist()))
        raise ValueError(f"{int(bad.sum())} edges lie inside one layer, e.g. {pairs}")
    return out
