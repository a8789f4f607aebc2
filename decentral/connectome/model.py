"""`Connectome`: one in-memory graph, whatever the export format it came from.

Neurons are indexed by bodyId; edges are a (pre, post, weight) table that already passed the
loader's minimum-synapse threshold. Keeping pandas tables (not a dense matrix) lets a full MANC
export (tens of thousands of neurons) load; dense matrices are built only for selected subgraphs.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from decentral.connectome.annotate import leg_neuropil_sort_key


@dataclass(frozen=True, eq=False)
class Connectome:
    """A validated connectome.

    neurons: indexed by bodyId; standard columns `bodyId, type, is_motor, transmitter,
        transmitter_source, hemilineage, leg_neuropils (tuple), neuropil_source, home_neuropil,
        is_interleg`, plus whatever else the export had.
    edges: `bodyId_pre, bodyId_post, weight` (synapse count), weight >= min_weight, unique pairs.
    roi_edges: `bodyId_pre, bodyId_post, roi, weight` for the kept edges, or None when the export
        has no per-ROI table.
    dropped: counts of what the threshold removed (the only thing the loader drops).
    """

    neurons: pd.DataFrame
    edges: pd.DataFrame
    roi_edges: pd.DataFrame | None
    source: str
    layout: str
    files: dict[str, str]
    min_weight: float
    dropped: dict[str, float] = field(default_factory=dict)
    synthetic: bool = False

    @property
    def n_neurons(self) -> int:
        return len(self.neurons)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    @property
    def n_synapses(self) -> float:
        return float(self.edges["weight"].sum())

    @property
    def label(self) -> str:
        """How to name the data in messages, plots and summaries (synthetic data says so)."""
        return f"SYNTHETIC {self.source}" if self.synthetic else self.source

    def leg_neuropils(self) -> list[str]:
        """Leg neuropils that are home to at least one motor neuron, in T1_L, T1_R, T2_L... order."""
        motor = self.neurons[self.neurons["is_motor"]]
        return sorted({leg for leg in motor["home_neuropil"] if leg}, key=leg_neuropil_sort_key)

    def adjacency(self, body_ids, min_weight: float | None = None) -> np.ndarray:
        """Dense float32 synapse-count matrix over `body_ids` (rows presynaptic), edges >= min_weight."""
        body_ids = np.asarray(body_ids, dtype=np.int64)
        index = pd.Index(body_ids)
        edges = self.edges
        if min_weight is not None:
            edges = edges[edges["weight"] >= min_weight]
        rows = index.get_indexer(edges["bodyId_pre"].to_numpy())
        cols = index.get_indexer(edges["bodyId_post"].to_numpy())
        keep = (rows >= 0) & (cols >= 0)
        matrix = np.zeros((len(body_ids), len(body_ids)), dtype=np.float32)
        matrix[rows[keep], cols[keep]] = edges["weight"].to_numpy()[keep]
        return matrix

    def summary(self) -> dict:
        """Counts for `decentral connectome summary` (plain JSON-able data)."""
        neurons = self.neurons
        motor = neurons["is_motor"]
        per_leg = {}
        for leg in sorted({h for h in neurons["home_neuropil"] if h}, key=leg_neuropil_sort_key):
            home = neurons["home_neuropil"] == leg
            per_leg[leg] = {
                "motor_neurons": int((home & motor).sum()),
                "local_interneurons": int((home & ~motor & ~neurons["is_interleg"]).sum()),
                "inter_leg_neurons_with_soma_here": int((home & neurons["is_interleg"]).sum()),
            }
        return {
            "source": self.source,
            "synthetic": self.synthetic,
            "layout": self.layout,
            "files": dict(self.files),
            "neurons": self.n_neurons,
            "motor_neurons": int(motor.sum()),
            "inter_leg_neurons": int(neurons["is_interleg"].sum()),
            "neurons_without_leg_neuropil": int((neurons["home_neuropil"] == "").sum()),
            "edges": self.n_edges,
            "synapses": int(round(self.n_synapses)),
            "min_weight": self.min_weight,
            "dropped": dict(self.dropped),
            "has_roi_connections": self.roi_edges is not None,
            "transmitters": dict(sorted(Counter(neurons.loc[~motor, "transmitter"]).items())),
            "transmitter_sources": dict(sorted(Counter(neurons["transmitter_source"]).items())),
            "neuropil_sources": dict(sorted(Counter(neurons["neuropil_source"]).items())),
            "legs": per_leg,
        }
