"""Weight initialisation schemes for connectome edges (report section 3.1.4) and the small dense parts.

Five schemes for the edge weights, registered in `INIT_REGISTRY` (names: `INIT_SCHEMES`):

- ``"connectome"`` (the report's retained choice): sigma = 3 exp(2 (N_ij / N_max - 1)), where N_ij is the
  edge's synapse count and N_max the largest count of the graph, and w ~ U([s sigma - 1, s sigma + 1]) with a
  random sign s = +-1. Strong connections start with large weights of either sign.
- ``"pytorch"``: PyTorch's default Linear scheme, w ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)), where fan_in is
  the in-degree (number of incoming edges) of the destination node rather than a dense layer width.
- ``"dale"`` (sign-constrained, as in flyvis): the sign of every outgoing edge of a neuron is fixed by the
  neuron's transmitter (acetylcholine +1, GABA and glutamate -1 by default) and only the magnitude is
  learned; the effective weight is sign * |parameter|, so the sign cannot flip during training. The
  magnitude starts as |U([sigma - 1, sigma + 1])| with the connectome sigma.
- ``"connectome_scaled"``: magnitudes proportional to the synapse counts, |w_ij| = c N_ij, with a random sign,
  and one factor c per call (one network, or one union's delayed edges) chosen so that the weights' mean
  square equals that of the ``"pytorch"`` scheme on the same edges: sum (c N_ij)^2 = sum 1 / (3 fan_in_j).
  The counts then set the *relative* strengths (a 470-synapse edge is 94x a 5-synapse one) while the network
  as a whole starts at the PyTorch scale, so it is not chaotic. The report's scheme compresses the counts
  through exp(2 (N/N_max - 1)) (at most a factor e^2 between edges) and adds +-1 noise, at about 3.4x the
  PyTorch RMS weight: the networks start chaotic (a 1e-6 state perturbation grows ~1e6-fold over 128 ticks;
  `decentral.brain.sensitivity`, `benchmarks/init_gradients.py`). Rescaling the report's weights to a target
  spectral radius does not fix that on the synthetic graph (still chaotic at radius 0.6, because one tick
  composes the forward edges of all layers); the mean-square rule here does.
- ``"dale_scaled"``: the same count-proportional, PyTorch-scaled magnitudes with Dale signs (as ``"dale"``).

Biases, observation-input weights and the readout use PyTorch's Linear scheme under every option.
All draws use a seeded `torch.Generator` in float64, then are cast, so a seed gives the same weights on any
machine.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from decentral.registries import registry

#: Default transmitter -> sign map of the Dale option. "unknown" covers missing or unlisted transmitters.
DEFAULT_DALE_SIGNS: dict[str, float] = {"acetylcholine": 1.0, "gaba": -1.0, "glutamate": -1.0, "unknown": 1.0}


def _uniform(shape, low, high, generator: torch.Generator) -> torch.Tensor:
    u = torch.rand(shape, generator=generator, dtype=torch.float64)
    return low + (high - low) * u


def connectome_sigma(counts: np.ndarray, n_max: float) -> torch.Tensor:
    """The report's scale sigma = 3 exp(2 (N_ij / N_max - 1)) for each edge's synapse count."""
    counts = torch.as_tensor(np.asarray(counts, dtype=np.float64))
    return 3.0 * torch.exp(2.0 * (counts / max(float(n_max), 1e-12) - 1.0))


def connectome_weights(counts: np.ndarray, n_max: float, generator: torch.Generator) -> torch.Tensor:
    """w ~ U([s sigma - 1, s sigma + 1]) with a random sign s per edge (report 3.1.4). Returns float64."""
    sigma = connectome_sigma(counts, n_max)
    sign = random_signs(sigma.shape[0], generator)
    return _uniform(sigma.shape, sign * sigma - 1.0, sign * sigma + 1.0, generator)


def pytorch_weights(fan_in: np.ndarray, generator: torch.Generator) -> torch.Tensor:
    """w ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)) per entry (fan_in clipped at 1). Returns float64."""
    bound = 1.0 / torch.sqrt(torch.as_tensor(np.maximum(np.asarray(fan_in, dtype=np.float64), 1.0)))
    return _uniform(bound.shape, -bound, bound, generator)


def dale_magnitudes(counts: np.ndarray, n_max: float, generator: torch.Generator) -> torch.Tensor:
    """Unsigned magnitudes |U([sigma - 1, sigma + 1])| for the Dale option. Returns float64."""
    sigma = connectome_sigma(counts, n_max)
    return _uniform(sigma.shape, sigma - 1.0, sigma + 1.0, generator).abs()


def count_scaled_magnitudes(counts: np.ndarray, fan_in: np.ndarray) -> torch.Tensor:
    """|w_e| = c N_e, with c such that sum_e (c N_e)^2 = sum_e 1 / (3 fan_in_e) (PyTorch's mean square). float64.

    1 / (3 fan_in) is the variance of U(+-1/sqrt(fan_in)), so the edges together carry the same energy as under
    the ``"pytorch"`` scheme; only its split over the edges follows the synapse counts.
    """
    counts = np.asarray(counts, dtype=np.float64)
    if counts.size == 0:
        return torch.zeros(0, dtype=torch.float64)
    target = float(np.sum(1.0 / (3.0 * np.maximum(np.asarray(fan_in, dtype=np.float64), 1.0))))
    scale = np.sqrt(target / max(float(np.sum(counts ** 2)), 1e-12))
    return torch.as_tensor(scale * counts)


def random_signs(n: int, generator: torch.Generator) -> torch.Tensor:
    return torch.where(torch.rand(n, generator=generator, dtype=torch.float64) < 0.5, -1.0, 1.0)


def transmitter_signs(transmitters: list[str | None], dale_signs: dict[str, float] | None = None) -> np.ndarray:
    """Map each neuron's transmitter name (case-insensitive; None/empty = "unknown") to its sign (+1 or -1)."""
    signs = {k.lower(): float(v) for k, v in (dale_signs or DEFAULT_DALE_SIGNS).items()}
    out = np.empty(len(transmitters), dtype=np.float64)
    for i, name in enumerate(transmitters):
        key = str(name).strip().lower() if name is not None and str(name).strip() and str(name) != "nan" else "unknown"
        if key not in signs:
            if "unknown" not in signs:
                raise ValueError(f"transmitter {name!r} of node {i} has no sign in dale_signs (and no 'unknown')")
            key = "unknown"
        value = signs[key]
        if value not in (1.0, -1.0):
            raise ValueError(f"dale sign of {key!r} must be +1 or -1, got {value}")
        out[i] = value
    return out


@dataclass(frozen=True)
class InitScheme:
    """One edge-initialisation scheme: `values(counts, n_max, fan_in, generator)` gives the initial edge
    parameters (the magnitudes, for a Dale scheme, whose signs come from the presynaptic transmitters)."""

    name: str
    values: Callable[[np.ndarray, float, np.ndarray, torch.Generator], torch.Tensor]
    dale: bool = False


INIT_REGISTRY: dict[str, InitScheme] = registry("brain.init")
"""Every edge-initialisation scheme by name; config validation reads its keys (`brain.init`)."""


def init_scheme(name: str, dale: bool = False):
    """Register an edge-initialisation scheme: adding one is this decorator on one function in this file."""
    def register(fn):
        INIT_REGISTRY.register(name, InitScheme(name, fn, dale))
        return fn
    return register


@init_scheme("connectome")
def _connectome(counts, n_max, fan_in, generator):
    return connectome_weights(counts, n_max, generator)


@init_scheme("pytorch")
def _pytorch(counts, n_max, fan_in, generator):
    return pytorch_weights(fan_in, generator)


@init_scheme("dale", dale=True)
def _dale(counts, n_max, fan_in, generator):
    return dale_magnitudes(counts, n_max, generator)


@init_scheme("connectome_scaled")
def _connectome_scaled(counts, n_max, fan_in, generator):
    magnitude = count_scaled_magnitudes(counts, fan_in)
    return random_signs(magnitude.shape[0], generator) * magnitude


@init_scheme("dale_scaled", dale=True)
def _dale_scaled(counts, n_max, fan_in, generator):
    return count_scaled_magnitudes(counts, fan_in)


INIT_SCHEMES = tuple(INIT_REGISTRY)
DALE_SCHEMES = tuple(name for name, scheme in INIT_REGISTRY.items() if scheme.dale)


def edge_init(
    scheme: str,
    counts: np.ndarray,
    n_max: float,
    fan_in: np.ndarray,
    src_sign: np.ndarray | None,
    generator: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Initial edge parameters under `scheme`, and the fixed signs for a Dale scheme (else None). float64."""
    entry = INIT_REGISTRY.get(scheme)
    if entry is None:
        raise ValueError(f"unknown init scheme {scheme!r}; expected one of {tuple(INIT_REGISTRY)}")
    if entry.dale and src_sign is None:
        raise ValueError(f"init={scheme!r} needs the transmitter of every presynaptic neuron")
    values = entry.values(counts, n_max, fan_in, generator)
    return values, (torch.as_tensor(np.asarray(src_sign, dtype=np.float64)) if entry.dale else None)
