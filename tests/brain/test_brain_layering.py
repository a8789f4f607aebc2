"""Layering: a partition of the nodes with no edge inside a layer; motor neurons last; the seed's layers."""

from __future__ import annotations

import numpy as np
import pytest

from decentral.brain import color_layers
from decentral.brain.layering import COLORING_STRATEGIES, validate_layers


def check_partition(layers, adjacency):
    n = adjacency.shape[0]
    flat = np.concatenate(layers)
    assert sorted(flat.tolist()) == list(range(n)), "every node in exactly one layer"
    layer_of = np.empty(n, dtype=int)
    for k, layer in enumerate(layers):
        layer_of[layer] = k
    src, dst = np.nonzero(adjacency)
    off_diagonal = src != dst
    assert (layer_of[src[off_diagonal]] != layer_of[dst[off_diagonal]]).all(), "no edge inside a layer"
    return layer_of


@pytest.mark.parametrize("strategy", COLORING_STRATEGIES)
def test_every_strategy_gives_a_proper_partition(strategy):
    rng = np.random.default_rng(0)
    adjacency = (rng.random((40, 40)) < 0.15) * rng.integers(5, 50, size=(40, 40))
    check_partition(color_layers(adjacency, strategy=strategy), adjacency)


def test_motor_neurons_come_after_every_other_layer_even_with_motor_edges():
    rng = np.random.default_rng(1)
    adjacency = (rng.random((30, 30)) < 0.2).astype(float)
    is_motor = np.zeros(30, dtype=bool)
    is_motor[20:] = True
    adjacency[20, 21] = adjacency[22, 23] = 7  # motor -> motor edges must still not share a layer
    layers = color_layers(adjacency, is_motor)
    layer_of = check_partition(layers, adjacency)
    assert layer_of[is_motor].min() > layer_of[~is_motor].max()
    check_partition(color_layers(adjacency, is_motor, motor_last=False), adjacency)


def test_random_sequential_is_reproducible_with_its_seed():
    rng = np.random.default_rng(2)
    adjacency = rng.random((25, 25)) < 0.2
    a = color_layers(adjacency, strategy="random_sequential", seed=3)
    b = color_layers(adjacency, strategy="random_sequential", seed=3)
    assert [x.tolist() for x in a] == [x.tolist() for x in b]


def test_validate_layers_rejects_missing_repeated_and_intra_layer_edges():
    adjacency = np.zeros((4, 4))
    adjacency[0, 1] = 1
    adjacency[2, 2] = 1  # a self-loop is allowed
    validate_layers([[0, 2, 3], [1]], adjacency)
    with pytest.raises(ValueError, match="exactly one layer"):
        validate_layers([[0, 2], [1]], adjacency)
    with pytest.raises(ValueError, match="exactly one layer"):
        validate_layers([[0, 2, 3], [1, 3]], adjacency)
    with pytest.raises(ValueError, match="inside one layer"):
        validate_layers([[0, 1], [2, 3]], adjacency)


def test_real_excerpt_reproduces_the_seed_layers(real_excerpt):
    """largest_first on the non-MN subgraph gives the seed's 11 colour layers (STATS.md); the MNs come last."""
    adjacency, is_motor, _ = real_excerpt
    layers = color_layers(adjacency, is_motor)
    check_partition(layers, adjacency)
    interneuron_layers = [layer for layer in layers if not is_motor[layer].any()]
    assert [len(layer) for layer in interneuron_layers] == [15, 12, 10, 10, 8, 10, 11, 5, 5, 4, 3]
    motor_layers = layers[len(interneuron_layers):]
    assert all(is_motor[layer].all() for layer in motor_layers)
    assert sum(len(layer) for layer in motor_layers) == 50
