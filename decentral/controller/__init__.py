"""The decentral controller: per-joint BrainRNNs plus a coordination BrainRNN, built from the wiring."""

from decentral.controller.build import build_controller_spec, load_wiring
from decentral.controller.variants import random_same_density, rewire_degree_preserving

__all__ = ["build_controller_spec", "load_wiring", "random_same_density", "rewire_degree_preserving"]
