"""The count-scaled inits: |w| follows the synapse counts at the PyTorch init's scale, and PPO can train it.

The report's scheme (3.1.4, `connectome`) is kept as it is. It makes the networks chaotic at the start: a 1e-6
hidden-state perturbation grows ~1e6-fold over a 128-tick rollout on the default config (PyTorch: it shrinks
to ~0.02). Backpropagated through whole 128-step trajectories (`ppo.bptt_chunk_length: 0`), its first-update
actor gradient norm is ~1e15 (`dale`, same magnitudes: ~1e12) against ~0.25 for PyTorch: far outside. With
truncated BPTT (8-step chunks) the explosion has no time to build up: 1.4 and 0.7. The count-scaled schemes are
within 2x of PyTorch either way (benchmarks/init_gradients.py prints all of these).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from decentral.brain import BrainRNN
from decentral.brain.init import connectome_sigma, connectome_weights, count_scaled_magnitudes, transmitter_signs
from decentral.brain.sensitivity import perturbation_growth
from decentral.config import load_config
from decentral.runners.first_update import first_update_gradient_norms


def random_graph(seed: int = 0, n: int = 40) -> np.ndarray:
    rng = np.random.default_rng(seed)
    adjacency = (rng.random((n, n)) < 0.15) * np.round(np.exp(rng.normal(2.5, 1.0, size=(n, n))) + 5)
    np.fill_diagonal(adjacency, 0)
    return adjacency


@pytest.mark.parametrize("init", ["connectome_scaled", "dale_scaled"])
def test_magnitudes_follow_the_counts_at_the_pytorch_mean_square(init):
    adjacency = random_graph()
    transmitters = list(np.random.default_rng(1).choice(["acetylcholine", "gaba", "glutamate"], size=40))
    net = BrainRNN(adjacency, n_inputs=3, n_outputs=1, transmitters=transmitters, init=init)
    src, dst = net.edge_index.numpy()
    counts = adjacency[src, dst]
    weights = net.edge_weights().detach().double().numpy()
    ratio = np.abs(weights) / counts
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-5)  # one factor for the whole network
    fan_in = (adjacency > 0).sum(0)[dst]
    np.testing.assert_allclose(np.sum(weights ** 2), np.sum(1.0 / (3.0 * fan_in)), rtol=1e-5)
    signs = np.sign(weights)
    if init == "dale_scaled":
        np.testing.assert_array_equal(signs, transmitter_signs(transmitters)[src])
    else:
        assert 0.3 < (signs > 0).mean() < 0.7  # random signs


def test_count_scaled_magnitudes_of_no_edges_is_empty():
    assert count_scaled_magnitudes(np.zeros(0), np.zeros(0)).shape == (0,)


def test_the_reports_scheme_is_unchanged():
    counts = np.array([5.0, 13.0, 470.0, 33.0])
    got = connectome_weights(counts, 470.0, torch.Generator().manual_seed(3))
    gen = torch.Generator().manual_seed(3)
    sigma = 3.0 * torch.exp(2.0 * (torch.as_tensor(counts) / 470.0 - 1.0))
    sign = torch.where(torch.rand(4, generator=gen, dtype=torch.float64) < 0.5, -1.0, 1.0)
    want = sign * sigma - 1.0 + 2.0 * torch.rand(4, generator=gen, dtype=torch.float64)
    torch.testing.assert_close(got, want)
    torch.testing.assert_close(connectome_sigma(counts, 470.0), sigma)


INITS = ("pytorch", "connectome_scaled", "dale_scaled", "connectome", "dale")


@pytest.fixture(scope="module")
def first_update_norms() -> dict[tuple[str, str], float]:
    """First mini-batch's actor gradient norm (before clipping) on the default config, one epoch, for whole
    trajectories (bptt 0) and for the config's own `ppo.bptt_chunk_length`."""
    norms = {}
    for bptt in ("0", "default"):
        extra = ["ppo.bptt_chunk_length=0"] if bptt == "0" else []
        for init in INITS if bptt == "0" else INITS[:3]:
            config = load_config("configs/default.yaml", [f"brain.init={init}", "ppo.num_learning_epochs=1",
                                                          "run.progress=false", *extra])
            norms[bptt, init] = first_update_gradient_norms(config).first
    return norms


@pytest.mark.parametrize("bptt", ["0", "default"])
@pytest.mark.parametrize("init", ["connectome_scaled", "dale_scaled"])
def test_count_scaled_first_update_is_within_10x_of_pytorch(first_update_norms, init, bptt):
    ratio = first_update_norms[bptt, init] / first_update_norms[bptt, "pytorch"]
    assert 0.1 < ratio < 10, first_update_norms


@pytest.mark.parametrize("init", ["connectome", "dale"])
def test_the_reports_magnitudes_are_far_outside_through_whole_trajectories(first_update_norms, init):
    # Measured: ~2.5e15 (connectome) and ~1e12 (dale) against ~0.27; 1e4x leaves a wide margin.
    assert first_update_norms["0", init] > 1e4 * first_update_norms["0", "pytorch"], first_update_norms


def union_of(init: str):
    from decentral.brain import BrainRNNUnion
    from decentral.controller import build_controller_spec, load_wiring
    from envs.joint_walker import AGENTS, JointWalkerSpec

    config = load_config("configs/default.yaml", [f"brain.init={init}"])
    spec = JointWalkerSpec(neighbourhood_k=config.env.neighbourhood_k)
    controller = build_controller_spec(config.brain, load_wiring(config.connectome), list(AGENTS),
                                       {a: spec.obs_dim(a) for a in AGENTS})
    return BrainRNNUnion([BrainRNN.from_wiring(w) for w in controller["networks"]],
                         [tuple(e) for e in controller["delayed_edges"]])


@pytest.mark.parametrize("init, chaotic", [("pytorch", False), ("connectome_scaled", False), ("dale_scaled", False),
                                           ("connectome", True), ("dale", True)])
def test_only_the_reports_magnitudes_start_chaotic(init, chaotic):
    growth = perturbation_growth(union_of(init), ticks=128)
    # Measured on the default config: ~9e5 for the report's magnitudes, <= 0.02 for the others.
    assert (growth > 1e3) if chaotic else (growth < 1.0), growth
