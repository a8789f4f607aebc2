"""Shared test set-up: one torch thread, the `slow` marker, and the path to ../shared data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="run the full (slow) learning checks")


def pytest_configure(config):
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        return
    skip_slow = pytest.mark.skip(reason="slow learning check: run with --runslow (CI runs the short version)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)


@pytest.fixture
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip(f"third-party data folder {SHARED} is absent")
    return SHARED


@pytest.fixture
def real_excerpt(shared_dir):
    """Adjacency (rows = presynaptic, bodyId order), motor flags and transmitters of the real 143-neuron excerpt."""
    from decentral.connectome import load_connectome

    connectome = load_connectome(shared_dir / "connectome" / "manc_t1l_standard_leg")
    neurons = connectome.neurons.sort_values("bodyId")
    ids = neurons["bodyId"].to_numpy()
    return connectome.adjacency(ids), neurons["is_motor"].to_numpy(bool), neurons["transmitter"].tolist()
