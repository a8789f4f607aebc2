"""From a connectome to the walker's wiring: one subgraph per joint plus a coordination subgraph.

Rules (docs/guides/connectomes.md repeats them):

- A walker leg is mapped to a fly leg neuropil (`{0: "LegNpT1_L", 1: "LegNpT1_R"}`); each walker
  leg needs its own neuropil, unless `mirror=True`: then two walker legs may share one, and the second
  gets a mirrored copy of the first's joint networks (mirror.py; assumes bilateral symmetry).
- Joint pool: the motor neurons whose home is that neuropil and whose MANC type starts with one of
  `JOINT_MN_TYPES[joint]` (walker hip <- thorax-coxa pools, knee <- femur-tibia pools). No pool
  neuron means an empty selection, which is an error.
- Joint subgraph: the pool plus the leg's *local* interneurons (non-motor, home = that neuropil,
  not inter-leg) with a path of at most `k_hops` edges (each >= `min_weight` synapses) to the pool
  through local interneurons of the same joint.
- Shared neurons: a neuron reachable from both joints of a leg joins exactly one. The hop search
  runs for both joints together, one hop at a time, so a neuron goes to the joint it reaches in
  fewer hops; at equal hops, to the joint receiving more of its synapses onto the previous hop's
  neurons (for hop 1, the motor pool itself); at equal synapses, to the hip. Every selected
  neuron therefore keeps a path to its own pool inside its own subgraph.
- Coordination subgraph: the inter-leg neurons (outputs in >= 2 leg neuropils) that reach at least
  one mapped neuropil and have at least one edge to or from a joint subgraph.
- Interface edges: every edge between the coordination subgraph and a joint subgraph, both ways.
- Hip-knee edges: the edges between the two joint subgraphs of one walker leg. `hip_knee="drop"` leaves
  them out (counted in `WalkerWiring.dropped`); `"delayed"` keeps them, and the controller wires them as
  one-tick delayed edges between the two joint networks, like the interface edges. Edges between joint
  subgraphs of different walker legs are always dropped and counted.

Node order in a joint subgraph: interneurons from the farthest hop to hop 1 (then by bodyId), then
motor neurons by pool order and bodyId, so the adjacency reads roughly feed-forward.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd

from decentral.connectome.annotate import leg_neuropil, leg_neuropil_sort_key
from decentral.connectome.mirror import add_mirrored_legs
from decentral.connectome.model import Connectome
from decentral.connectome.wiring import (
    COORDINATION,
    HIP_KNEE_MODES,
    MN_POOL_ROLES,
    InterfaceEdge,
    Subgraph,
    WalkerWiring,
    leg_of,
)
from decentral.errors import UserError

JOINTS = ("hip", "knee")
# Walker joint -> MANC motor-neuron type prefixes (case-insensitive); their roles are `MN_POOL_ROLES`.
JOINT_MN_TYPES: dict[str, tuple[str, ...]] = {
    "hip": ("Sternal anterior rotator", "Sternal posterior rotator", "Pleural remotor/abductor"),
    "knee": ("Ti extensor", "Ti flexor", "Acc. ti flexor"),
}
DEFAULT_LEG_NEUROPILS = {0: "LegNpT1_L", 1: "LegNpT1_R"}
__all__ = ["COORDINATION", "DEFAULT_LEG_NEUROPILS", "HIP_KNEE_MODES", "JOINTS", "JOINT_MN_TYPES", "MN_POOL_ROLES",
           "InterfaceEdge", "Subgraph", "WalkerWiring", "default_leg_map", "joint_pool", "partition_leg",
           "select_joint_subgraph", "select_walker_wiring"]


def joint_pool(cell_type: str, joint: str) -> str | None:
    """The `JOINT_MN_TYPES[joint]` prefix a motor-neuron type belongs to, or None.

    Prefix matching keeps `Acc. ti flexor MN` out of the `Ti flexor` pool and accepts suffixes
    such as `Ti flexor MN` or `Ti flexor MN (T1)`.
    """
    lowered = cell_type.strip().lower()
    for prefix in JOINT_MN_TYPES[joint]:
        p = prefix.lower()
        if lowered == p or (lowered.startswith(p) and not lowered[len(p)].isalpha()):
            return prefix
    return None


def _check_joint(joint: str) -> None:
    if joint not in JOINT_MN_TYPES:
        raise UserError(f"unknown joint {joint!r} (expected one of: {', '.join(JOINT_MN_TYPES)})")


def _check_neuropil(connectome: Connectome, neuropil: str) -> str:
    name = leg_neuropil(neuropil)
    if name is None:
        raise UserError(f"{neuropil!r} is not a leg neuropil name (expected e.g. LegNpT1_L or LegNp(T1)(L))")
    return name


def _check_k_hops(k_hops: int) -> int:
    if isinstance(k_hops, bool) or not isinstance(k_hops, (int, np.integer)) or k_hops < 0:
        raise UserError(f"k_hops {k_hops!r} must be an integer >= 0")
    return int(k_hops)


def _check_selection_weight(connectome: Connectome, min_weight: float) -> float:
    try:
        value = float(min_weight)
    except (TypeError, ValueError):
        raise UserError(f"min_weight {min_weight!r} is not a number") from None
    if value < connectome.min_weight:
        raise UserError(
            f"selection min_weight {min_weight} is below the loader's {connectome.min_weight:g}: "
            "those edges were already dropped; reload with a lower min_weight"
        )
    return value


def _pool_members(connectome: Connectome, neuropil: str, joint: str) -> dict[int, str]:
    neurons = connectome.neurons
    motor = neurons[neurons["is_motor"] & (neurons["home_neuropil"] == neuropil)]
    pools = {int(b): joint_pool(t, joint) for b, t in zip(motor["bodyId"], motor["type"])}
    pools = {b: p for b, p in pools.items() if p is not None}
    if not pools:
        present = ", ".join(connectome.leg_neuropils()) or "none"
        raise UserError(
            f"{connectome.label}: no {joint} motor neurons ({', '.join(JOINT_MN_TYPES[joint])}) in {neuropil}; "
            f"leg neuropils with motor neurons: {present}"
        )
    return pools


def _local_interneurons(connectome: Connectome, neuropil: str) -> set[int]:
    n = connectome.neurons
    mask = ~n["is_motor"] & ~n["is_interleg"] & (n["home_neuropil"] == neuropil)
    return set(int(b) for b in n.loc[mask, "bodyId"])


def _hop_search(
    edges: pd.DataFrame, pools: dict[str, dict[int, str]], eligible: set[int], k_hops: int
) -> dict[str, dict[int, int]]:
    """Competitive upstream search: see the module docstring for the shared-neuron rule."""
    claimed: dict[str, dict[int, int]] = {j: {b: 0 for b in pool} for j, pool in pools.items()}
    frontier = {j: set(pool) for j, pool in pools.items()}
    unclaimed = set(eligible) - {b for pool in pools.values() for b in pool}
    order = {j: i for i, j in enumerate(pools)}
    pre = edges["bodyId_pre"].to_numpy()
    post = edges["bodyId_post"].to_numpy()
    # Only edges from an eligible neuron onto an eligible or pool neuron can ever count; keeping just those
    # (in table order, so every sum below is the same) makes each hop cost the leg's edges, not the export's.
    reachable = np.isin(pre, np.fromiter(eligible, dtype=np.int64, count=len(eligible)))
    reachable &= np.isin(post, np.array(sorted(set(eligible) | {b for pool in pools.values() for b in pool}), dtype=np.int64))
    pre, post = pre[reachable], post[reachable]
    weight = edges["weight"].to_numpy(dtype=np.float64)[reachable]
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


def _subgraph(connectome: Connectome, name: str, members: dict[int, int], pools: dict[int, str], min_weight: float) -> Subgraph:
    neurons = connectome.neurons
    pool_order = {p: i for i, p in enumerate(MN_POOL_ROLES)}
    inter = sorted((b for b in members if b not in pools), key=lambda b: (-members[b], b))
    motor = sorted((b for b in members if b in pools), key=lambda b: (pool_order.get(pools[b], 99), b))
    ids = np.array(inter + motor, dtype=np.int64)
    rows = neurons.loc[ids]
    return Subgraph(
        name=name,
        body_ids=ids,
        adjacency=connectome.adjacency(ids, min_weight),
        types=[str(t) for t in rows["type"]],
        transmitters=[str(t) for t in rows["transmitter"]],
        is_motor=rows["is_motor"].to_numpy(dtype=bool),
        mn_pool=[pools.get(int(b), "") for b in ids],
        hops=np.array([members[int(b)] for b in ids], dtype=np.int64),
    )


def _selection_edges(connectome: Connectome, min_weight: float) -> pd.DataFrame:
    edges = connectome.edges
    return edges[edges["weight"] >= min_weight]


def partition_leg(
    connectome: Connectome, neuropil: str, k_hops: int = 2, min_weight: float = 5
) -> dict[str, Subgraph]:
    """Both joint subgraphs of one leg neuropil, disjoint by the shared-neuron rule."""
    neuropil = _check_neuropil(connectome, neuropil)
    k_hops = _check_k_hops(k_hops)
    min_weight = _check_selection_weight(connectome, min_weight)
    pools = {joint: _pool_members(connectome, neuropil, joint) for joint in JOINTS}
    members = _hop_search(_selection_edges(connectome, min_weight), pools, _local_interneurons(connectome, neuropil), k_hops)
    return {joint: _subgraph(connectome, joint, members[joint], pools[joint], min_weight) for joint in JOINTS}


def select_joint_subgraph(
    connectome: Connectome,
    neuropil: str,
    joint: str,
    k_hops: int = 2,
    min_weight: float = 5,
    exclude: Iterable[int] | None = None,
) -> Subgraph:
    """One joint's subgraph in one leg neuropil.

    exclude=None (default) applies the shared-neuron rule against the leg's other joint, so the
    result equals that joint in `select_walker_wiring`. An iterable of bodyIds instead searches for
    this joint alone, never entering those neurons (`exclude=()` returns every neuron within
    `k_hops`, shared ones included).
    """
    _check_joint(joint)
    if exclude is None:
        return partition_leg(connectome, neuropil, k_hops, min_weight)[joint]
    neuropil = _check_neuropil(connectome, neuropil)
    k_hops = _check_k_hops(k_hops)
    min_weight = _check_selection_weight(connectome, min_weight)
    excluded = {int(b) for b in exclude}
    pool = {b: p for b, p in _pool_members(connectome, neuropil, joint).items() if b not in excluded}
    if not pool:
        raise UserError(f"{connectome.label}: every {joint} motor neuron in {neuropil} is excluded")
    eligible = _local_interneurons(connectome, neuropil) - excluded
    members = _hop_search(_selection_edges(connectome, min_weight), {joint: pool}, eligible, k_hops)[joint]
    return _subgraph(connectome, joint, members, pool, min_weight)


def _check_leg_map(connectome: Connectome, leg_neuropils: dict[int, str], mirror: bool) -> dict[int, str]:
    if not leg_neuropils:
        raise UserError("leg_neuropils is empty: map each walker leg to a leg neuropil, e.g. {0: 'LegNpT1_L', 1: 'LegNpT1_R'}")
    mapping: dict[int, str] = {}
    for leg, neuropil in sorted(leg_neuropils.items()):
        if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)) or leg < 0:
            raise UserError(f"walker leg {leg!r} must be an integer >= 0")
        mapping[int(leg)] = _check_neuropil(connectome, neuropil)
    legs_of: dict[str, list[int]] = {}
    for leg, neuropil in mapping.items():
        legs_of.setdefault(neuropil, []).append(leg)
    present = ", ".join(connectome.leg_neuropils()) or "none"
    for neuropil, legs in legs_of.items():
        if len(legs) == 2 and not mirror:
            raise UserError(
                f"walker legs {legs[0]} and {legs[1]} are both mapped to {neuropil}: each walker leg needs its own "
                f"leg neuropil ({connectome.label} has: {present}), or set mirror (config `connectome.mirror: true`, "
                f"`decentral connectome --mirror`) to give leg {legs[1]} a mirrored copy of leg {legs[0]}'s wiring, "
                "which assumes bilateral symmetry"
            )
        if len(legs) > 2:
            raise UserError(
                f"walker legs {', '.join(map(str, legs))} are all mapped to {neuropil}: a mirrored copy stands for "
                "the other side's leg, so at most two walker legs can share a leg neuropil"
            )
    if mirror and all(len(legs) == 1 for legs in legs_of.values()):
        raise UserError(
            "mirror is set but every walker leg has its own leg neuropil ("
            + ", ".join(f"{k}: {v}" for k, v in mapping.items())
            + "): nothing to mirror; map two legs to one neuropil (e.g. {0: LegNpT1_L, 1: LegNpT1_L}) or unset mirror"
        )
    return mapping


def _check_hip_knee(hip_knee: str) -> str:
    if hip_knee not in HIP_KNEE_MODES:
        raise UserError(f"hip_knee {hip_knee!r}: expected one of {', '.join(HIP_KNEE_MODES)}")
    return hip_knee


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

    # Joint membership as arrays (one position per joint neuron), looked up for all edges at once.
    net_names = list(joints)
    joint_ids = pd.Index(np.concatenate([s.body_ids for s in joints.values()]))
    net_of = np.concatenate([np.full(s.n_nodes, k, dtype=np.int64) for k, s in enumerate(joints.values())])
    local = np.concatenate([np.arange(s.n_nodes, dtype=np.int64) for s in joints.values()])
    edges = _selection_edges(connectome, min_weight)
    neurons = connectome.neurons
    mapped = set(mapping.values())
    candidates = neurons[neurons["is_interleg"] & neurons["leg_neuropils"].map(lambda legs: bool(mapped & set(legs)))]
    candidate_ids = candidates["bodyId"].to_numpy(dtype=np.int64)
    pre, post = edges["bodyId_pre"].to_numpy(), edges["bodyId_post"].to_numpy()
    weight = edges["weight"].to_numpy()
    joint_pre, joint_post = joint_ids.get_indexer(pre), joint_ids.get_indexer(post)
    in_joint_pre, in_joint_post = joint_pre >= 0, joint_post >= 0
    touching = (np.isin(pre, candidate_ids) & in_joint_post) | (np.isin(post, candidate_ids) & in_joint_pre)
    touched = np.union1d(pre[touching], post[touching])
    coord_ids = [int(b) for b in np.sort(candidate_ids)[np.isin(np.sort(candidate_ids), touched)]]
    if not coord_ids:
        raise UserError(
            f"{connectome.label}: no inter-leg neurons touch the selected joint subgraphs of "
            f"{', '.join(mapping.values())} (inter-leg = outputs in >= 2 leg neuropils; this needs per-ROI "
            "connections or outputRois/roiInfo/seed_rois columns)"
        )
    coordination = _subgraph(connectome, COORDINATION, {b: -1 for b in coord_ids}, {}, min_weight)
    coord_index = pd.Index(np.asarray(coord_ids, dtype=np.int64))
    coord_pre, coord_post = coord_index.get_indexer(pre), coord_index.get_indexer(post)

    def edge_list(mask, src_net, src_index, dst_net, dst_index) -> list[InterfaceEdge]:
        """InterfaceEdges of the masked edges, in edge-table order (network ids -> names)."""
        return [InterfaceEdge(*e) for e in zip(src_net(mask), src_index[mask].tolist(), dst_net(mask),
                                               dst_index[mask].tolist(), weight[mask].astype(float).tolist())]

    def coordination_net(mask) -> list[str]:
        return [COORDINATION] * int(mask.sum())

    def joint_net(positions):
        return lambda mask: [net_names[k] for k in net_of[positions[mask]].tolist()]

    local_pre = np.where(in_joint_pre, local[joint_pre], -1)
    local_post = np.where(in_joint_post, local[joint_post], -1)
    up = (coord_pre >= 0) & in_joint_post
    down = in_joint_pre & (coord_post >= 0)
    interface = (edge_list(up, coordination_net, coord_pre, joint_net(joint_post), local_post)
                 + edge_list(down, joint_net(joint_pre), local_pre, coordination_net, coord_post))

    # Joint -> joint edges: inside one walker leg they are the hip-knee edges; across legs, always dropped.
    both = in_joint_pre & in_joint_post
    both &= np.where(both, net_of[joint_pre] != net_of[joint_post], False)
    joint_edges = edge_list(both, joint_net(joint_pre), local_pre, joint_net(joint_post), local_post)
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
    dropped["local_interneurons_beyond_k_hops"] = int(len(leg_local - set(joint_ids.tolist())))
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


def default_leg_map(connectome: Connectome) -> dict[int, str]:
    """Walker leg i -> the i-th leg neuropil with motor neurons (T1_L, T1_R, T2_L, ...)."""
    legs = connectome.leg_neuropils()
    if not legs:
        n_motor = int(connectome.neurons["is_motor"].sum())
        why = (f"its {n_motor} motor neurons have no leg neuropil (per-ROI connections, inputRois/outputRois, roiInfo, "
               "seed_rois, target or somaNeuromere + rootSide name one)" if n_motor else
               "it has no motor neurons (class mentioning 'motor', or a type containing 'MN')")
        raise UserError(f"{connectome.label}: no joint can be selected: {why}, and every joint network is the "
                        "premotor circuit upstream of that joint's motor pool")
    return dict(enumerate(sorted(legs, key=leg_neuropil_sort_key)))
