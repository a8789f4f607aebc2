"""Connectome layer: load real exports (or the synthetic default) and select the walker's wiring.

- `load_connectome(path, min_weight=5)`: neuPrint traced-adjacency tables, the MANC v1.0 flat export
  and the MANC v1.0 Neo4j feather export, as CSV, feather or parquet -> `Connectome`.
- `write_synthetic_connectome` / `synthetic_connectome`: a deterministic, SYNTHETIC MANC-like graph
  in the neuPrint layout, loaded through the same loader.
- `select_walker_wiring(connectome, {0: "LegNpT1_L", 1: "LegNpT1_R"})`: one `Subgraph` per walker
  joint (hip <- thorax-coxa motor pools, knee <- femur-tibia pools) plus a coordination subgraph of
  inter-leg neurons, and the interface edges between them (`WalkerWiring`, wiring.py). `mirror=True` lets two
  walker legs share one neuropil (mirrored copies, mirror.py); `hip_knee="delayed"` keeps each leg's
  hip<->knee edges for the controller.
"""

from decentral.connectome.loader import DEFAULT_MIN_WEIGHT, load_connectome
from decentral.connectome.model import Connectome
from decentral.connectome.selection import (
    COORDINATION,
    DEFAULT_LEG_NEUROPILS,
    HIP_KNEE_MODES,
    JOINT_MN_TYPES,
    JOINTS,
    MN_POOL_ROLES,
    InterfaceEdge,
    Subgraph,
    WalkerWiring,
    default_leg_map,
    partition_leg,
    select_joint_subgraph,
    select_walker_wiring,
)
from decentral.connectome.synthetic import generate_synthetic_tables, synthetic_connectome, write_synthetic_connectome

__all__ = [
    "COORDINATION",
    "Connectome",
    "DEFAULT_LEG_NEUROPILS",
    "DEFAULT_MIN_WEIGHT",
    "HIP_KNEE_MODES",
    "InterfaceEdge",
    "JOINTS",
    "JOINT_MN_TYPES",
    "MN_POOL_ROLES",
    "Subgraph",
    "WalkerWiring",
    "default_leg_map",
    "generate_synthetic_tables",
    "load_connectome",
    "partition_leg",
    "select_joint_subgraph",
    "select_walker_wiring",
    "synthetic_connectome",
    "write_synthetic_connectome",
]
