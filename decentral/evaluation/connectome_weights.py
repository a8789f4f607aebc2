"""Trained and initial edge weights against the connectome's synapse counts (does training keep them?).

The initial weights are those of the run's iteration-0 checkpoint when there is one, otherwise the actor
rebuilt from the checkpoint's controller spec without loading the trained state: every BrainRNN and the
union seed their weights from the spec (`brain.seed`), so the rebuild is the network training started from
(a test checks this against a freshly built runner).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from decentral.assembly.checkpoint import checkpoint_path, load_checkpoint
from decentral.assembly.parts import parts_of_checkpoint
from decentral.assembly.policy import TrainedPolicy, load_trained_policy
from decentral.brain import BrainRNNUnion


@dataclass
class EdgeWeights:
    """One group of edges (a network's own edges, or the interface edges): counts and effective weights."""

    name: str
    synapses: np.ndarray
    trained: np.ndarray
    initial: np.ndarray


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Spearman rank correlation (average ranks for ties); nan when either side is constant or too short."""
    if len(x) < 3:
        return float("nan")
    rx, ry = pd.Series(x).rank().to_numpy(), pd.Series(y).rank().to_numpy()
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def initial_union(policy: TrainedPolicy, run_dir: Path) -> tuple[BrainRNNUnion, str]:
    """The union training started from, and where it came from (for the JSON and the figure)."""
    first = checkpoint_path(run_dir, 0)
    if first.is_file() and first != policy.checkpoint:
        return load_trained_policy(run_dir, first).actor.union, str(first)
    actor = parts_of_checkpoint(load_checkpoint(policy.checkpoint), policy.checkpoint).build_actor()
    return actor.union, (f"rebuilt from {policy.checkpoint.name}'s controller spec "
                         f"(brain.seed {policy.config.brain.seed})")


def edge_weights(trained: BrainRNNUnion, initial: BrainRNNUnion) -> list[EdgeWeights]:
    """Per network (union order) and for the delayed interface edges, if any."""
    groups = []
    with torch.no_grad():
        for net, net0 in zip(trained.nets, initial.nets):
            src, dst = net.edge_index.numpy()
            groups.append(EdgeWeights(net.name, net.adjacency[src, dst], net.edge_weights().numpy().copy(),
                                      net0.edge_weights().numpy().copy()))
        if trained.delayed_edges:
            counts = np.array([e[4] for e in trained.delayed_edges])
            groups.append(EdgeWeights("interface (delayed)", counts, trained.delayed_weights().numpy().copy(),
                                      initial.delayed_weights().numpy().copy()))
    return groups


def weight_summary(group: EdgeWeights) -> dict:
    change = np.linalg.norm(group.trained - group.initial) / max(np.linalg.norm(group.initial), 1e-12)
    return {
        "edges": int(group.synapses.size),
        "spearman_trained": spearman(group.synapses, np.abs(group.trained)),
        "spearman_initial": spearman(group.synapses, np.abs(group.initial)),
        "spearman_trained_vs_initial": spearman(np.abs(group.initial), np.abs(group.trained)),
        "mean_abs_trained": float(np.abs(group.trained).mean()) if group.trained.size else float("nan"),
        "mean_abs_initial": float(np.abs(group.initial).mean()) if group.initial.size else float("nan"),
        "relative_change": float(change),
    }
