"""The walker selection and annotation as they were before issue 25's vectorisation, kept verbatim as the
reference the vectorised code is tested against (tests/connectome/test_connectome_vectorised.py). Not used by the package.

Copied from decentral/connectome/selection.py and annotate.py at commit b608114 (only the functions whose
bodies changed; every helper they call is unchanged and imported from the package).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from decentral.connectome.annotate import leg_neuropil
from decentral.connectome.mirror import add_mirrored_legs
from decentral.connectome.model import Connectome
from decentral.connectome.selection import (
    COORDINATION,
    DEFAULT_LEG_NEUROPILS,
    JOINTS,
    InterfaceEdge,
    Subgraph,
    WalkerWiring,
    _check_hip_knee,
    _check_k_hops,
    _check_leg_map,
    _check_neuropil,
    _check_selection_weight,
    _local_interneurons,
    _pool_members,
    _selection_edges,
    _subgraph,
    leg_of,
)
from decentral.errors import UserError


def roi_table_counts(roi_edges: pd.DataFrame | None, key: str) -> dict[int, dict[str, float]]:
    """{bodyId: {leg neuropil: synapses}} from per-ROI rows, grouped on `key` (pre or post side)."""
    if roi_edges is None or roi_edges.empty:
        return {}
    legs = roi_edges["roi"].map(leg_neuropil)
    rows = roi_edges.assign(leg=legs).dropna(subset=["leg"])
    sums = rows.groupby([key, "leg"], sort=False)["weight"].sum()
    counts: dict[int, dict[str, float]] = {}
    for (body, leg), weight in sums.items():
        counts.setdefault(int(body), {})[leg] = float(weight)
    return counts


def hop_search(
    edges: pd.DataFrame, pools: dict[str, dict[int, str]], eligible: set[int], k_hops: int
) -> dict[str, dict[int, int]]:
    """Competitive upstream search: see the module docstring for the shared-neuron rule."""
    claimed: dict[str, dict[int, int]] = {j: {b: 0 for b in pool} for j, pool in pools.items()}
    frontier = {j: set(pool) for j, pool in pools.items()}
    unclaimed = set(eligible) - {b for pool in pools.values() for b in pool}
    order = {j: i for i, j in enumerate(pools)}
    pre = edges["bodyId_pre"].to_numpy()
    post = edges["bodyId_post"].to_numpy()
    weight = edges["weight"].to_numpy(dtype=np.float64)
    for hop in range(1, k_hops + 1):
        scores: dict[int, dict[str, float]] = {}
        candidate = np.isin(pre, list(unclaimed)) if unclaimed else np.zeros(len(pre), dtype=bool)
        for joint, nodes in frontier.items():
            mask = candidate & np.isin(post, list(nodes))
            if not mask.any():
                continue
            sums = pd.Series(weight[mask]).groupby(pre[mask]).sum()
            for body, total in sums.items():
                scores.setdefault(int(body), {})[joint] = float(total)
        frontier = {j: set() for j in pools}
        for body, by_joint in scores.items():
            best = min(by_joint, key=lambda j: (-by_joint[j], order[j]))
            claimed[best][body] = hop
            frontier[best].add(body)
            unclaimed.discard(body)
        if not scores:
            break
    return claimed


def partition_leg(
    connectome: Connectome, neuropil: str, k_hops: int = 2, min_weight: float = 5
) -> dict[str, Subgraph]:
    """Both joint subgraphs of one leg neuropil, disjoint by the shared-neuron rule."""
    neuropil = _check_neuropil(connectome, neuropil)
    k_hops = _check_k_hops(k_hops)
    min_weight = _check_selection_weight(connectome, min_weight)
    pools = {joint: _pool_members(connectome, neuropil, joint) for joint in JOINTS}
    members = hop_search(_selection_edges(connectome, min_weight), pools, _local_interneurons(connectome, neuropil), k_hops)
    return {joint: _subgraph(connectome, joint, members[joint], pools[joint], min_weight) for joint in JOINTS}


def select_walker_wiring(
    connectome: Connectome,
    leg_neuropils: dict[int, str] | None = None,
    k_hops: int = 2,
    min_weight: float = 5,
    *,
    mirror: bool = False,
    hip_knee: str = "drop",
) -> WalkerWiring:
    """Joint subgraphs `hip_<leg>`/`knee_<leg>` for each mapped walker leg, plus coordination.

    Any number of walker legs may be mapped (the shared single-leg excerpt supports `{0: "LegNpT1_L"}`);
    BipedalWalker needs legs 0 and 1, which the controller checks. With `mirror=True` two walker legs may
    share a neuropil: the higher-numbered one gets a mirrored copy of the other's joint networks and of their
    interface and hip-knee edges (`decentral.connectome.mirror`). `hip_knee` ("drop" or "delayed") says
    whether the controller keeps the edges between a leg's hip and knee networks; they are recorded in
    `WalkerWiring.hip_knee_edges` either way.
    """
    mapping = _check_leg_map(connectome, DEFAULT_LEG_NEUROPILS if leg_neuropils is None else leg_neuropils, mirror)
    k_hops = _check_k_hops(k_hops)
    min_weight = _check_selection_weight(connectome, min_weight)
    hip_knee = _check_hip_knee(hip_knee)
    originals: dict[str, int] = {}  # neuropil -> the first walker leg mapped to it
    mirrored: dict[int, int] = {}  # walker leg -> the walker leg whose networks it copies
    for leg, neuropil in mapping.items():
        if neuropil in originals:
            mirrored[leg] = originals[neuropil]
        else:
            originals[neuropil] = leg
    joints: dict[str, Subgraph] = {}
    for neuropil, leg in originals.items():
        for joint, sub in partition_leg(connectome, neuropil, k_hops, min_weight).items():
            name = f"{joint}_{leg}"
            joints[name] = Subgraph(name, sub.body_ids, sub.adjacency, sub.types, sub.transmitters,
                                    sub.is_motor, sub.mn_pool, sub.hops)

    owner = pd.Series(
        np.concatenate([np.full(s.n_nodes, n, dtype=object) for n, s in joints.items()]),
        index=np.concatenate([s.body_ids for s in joints.values()]),
    )
    local = pd.Series(np.concatenate([np.arange(s.n_nodes) for s in joints.values()]), index=owner.index)
    edges = _selection_edges(connectome, min_weight)
    neurons = connectome.neurons
    mapped = set(mapping.values())
    candidates = neurons[neurons["is_interleg"] & neurons["leg_neuropils"].map(lambda legs: bool(mapped & set(legs)))]
    candidate_ids = candidates["bodyId"].to_numpy(dtype=np.int64)
    pre, post = edges["bodyId_pre"].to_numpy(), edges["bodyId_post"].to_numpy()
    weight = edges["weight"].to_numpy()
    in_joint_pre, in_joint_post = np.isin(pre, owner.index), np.isin(post, owner.index)
    touching = (np.isin(pre, candidate_ids) & in_joint_post) | (np.isin(post, candidate_ids) & in_joint_pre)
    touched = set(pre[touching]) | set(post[touching])
    coord_ids = [int(b) for b in sorted(candidate_ids) if b in touched]
    if not coord_ids:
        raise UserError(
            f"{connectome.label}: no inter-leg neurons touch the selected joint subgraphs of "
            f"{', '.join(mapping.values())} (inter-leg = outputs in >= 2 leg neuropils; this needs per-ROI "
            "connections or outputRois/roiInfo/seed_rois columns)"
        )
    coordination = _subgraph(connectome, COORDINATION, {b: -1 for b in coord_ids}, {}, min_weight)
    coord_index = pd.Series(np.arange(len(coord_ids)), index=coord_ids)

    interface: list[InterfaceEdge] = []
    up = np.isin(pre, coord_ids) & in_joint_post
    down = in_joint_pre & np.isin(post, coord_ids)
    for a, b, w in zip(pre[up], post[up], weight[up]):
        interface.append(InterfaceEdge(COORDINATION, int(coord_index[a]), owner[b], int(local[b]), float(w)))
    for a, b, w in zip(pre[down], post[down], weight[down]):
        interface.append(InterfaceEdge(owner[a], int(local[a]), COORDINATION, int(coord_index[b]), float(w)))

    # Joint -> joint edges: inside one walker leg they are the hip-knee edges; across legs, always dropped.
    both = in_joint_pre & in_joint_post
    joint_edges = [InterfaceEdge(owner[a], int(local[a]), owner[b], int(local[b]), float(w))
                   for a, b, w in zip(pre[both], post[both], weight[both]) if owner[a] != owner[b]]
    hip_knee_edges = [e for e in joint_edges if leg_of(e.src_net) == leg_of(e.dst_net)]
    across_legs = [e for e in joint_edges if leg_of(e.src_net) != leg_of(e.dst_net)]

    joints, interface, hip_knee_edges = add_mirrored_legs(joints, interface, hip_knee_edges, mirrored)
    net_order = {n: i for i, n in enumerate([*joints, COORDINATION])}

    def order(e: InterfaceEdge):
        return net_order[e.src_net], e.src_index, net_order[e.dst_net], e.dst_index

    interface.sort(key=order)
    hip_knee_edges.sort(key=order)
    left_out = sorted(across_legs + (hip_knee_edges if hip_knee == "drop" else []), key=order)
    dropped: dict[str, int] = {
        "joint_to_joint_edges": len(left_out),
        "joint_to_joint_synapses": int(round(sum(e.weight for e in left_out))),
    }
    for e in left_out:
        key = f"{e.src_net}->{e.dst_net}"
        dropped[key] = dropped.get(key, 0) + 1
    dropped["inter_leg_neurons_without_interface"] = int(len(candidate_ids) - len(coord_ids))
    leg_local = set().union(*(_local_interneurons(connectome, n) for n in originals))
    dropped["local_interneurons_beyond_k_hops"] = int(len(leg_local - set(owner.index)))
    return WalkerWiring(
        joints=joints,
        coordination=coordination,
        interface_edges=interface,
        leg_neuropils=mapping,
        k_hops=k_hops,
        min_weight=min_weight,
        dropped=dropped,
        source=connectome.source,
        synthetic=connectome.synthetic,
        hip_knee=hip_knee,
        hip_knee_edges=hip_knee_edges,
        mirrored=mirrored,
    )


