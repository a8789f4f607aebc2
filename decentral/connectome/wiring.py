"""The walker's wiring as plain data: one `Subgraph` per network and the edges between networks.

`select_walker_wiring` (selection.py) builds a `WalkerWiring`; the controller turns it into BrainRNNs and
one-tick delayed edges. Two kinds of between-network edges exist:

- interface edges: coordination <-> joint, both ways (always kept, delayed by one tick);
- hip-knee edges: joint -> joint inside one walker leg (`hip_knee`: ``"drop"`` leaves them out, ``"delayed"``
  keeps them as one-tick delayed edges between the leg's two joint networks).

Mirrored legs (`mirrored`): a walker leg whose networks are copies of another walker leg's (same neurons,
edges and synapse counts), used when both walker legs map to one fly leg neuropil. A copy keeps the real
bodyIds in `body_ids` (its data are those neurons'); its `node_ids` are the negated bodyIds (-b = the mirror
image of neuron b), so node ids never collide across the copies.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

COORDINATION = "coordination"
# MANC motor-neuron type prefix -> the pool's role in the walker joint it drives.
MN_POOL_ROLES: dict[str, str] = {
    "Sternal anterior rotator": "swing",
    "Sternal posterior rotator": "stance",
    "Pleural remotor/abductor": "stance",
    "Ti extensor": "extensor",
    "Ti flexor": "flexor",
    "Acc. ti flexor": "flexor",
}
HIP_KNEE_MODES = ("drop", "delayed")


def leg_of(network: str) -> int | None:
    """Walker leg of a joint network name (`hip_1` -> 1); None for coordination."""
    if network == COORDINATION:
        return None
    return int(network.rsplit("_", 1)[1])


@dataclass(frozen=True, eq=False)
class Subgraph:
    """One network's wiring as plain numpy data (what a BrainRNN is built from).

    adjacency[i, j] = synapses from node i (pre) to node j (post); 0 = no edge.
    mn_pool: the MN type prefix of each motor neuron ("" for interneurons);
    hops: shortest path length to the joint's motor pool (0 for motor neurons, -1 in coordination).
    mirror_of: name of the network this one is a mirrored copy of ("" for an original).
    """

    name: str
    body_ids: np.ndarray
    adjacency: np.ndarray
    types: list[str]
    transmitters: list[str]
    is_motor: np.ndarray
    mn_pool: list[str] = field(default_factory=list)
    hops: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    mirror_of: str = ""

    @property
    def n_nodes(self) -> int:
        return int(len(self.body_ids))

    @property
    def n_edges(self) -> int:
        return int(np.count_nonzero(self.adjacency))

    @property
    def node_ids(self) -> np.ndarray:
        """Unique ids within a walker wiring: the bodyIds, negated in a mirrored copy."""
        return -self.body_ids if self.mirror_of else self.body_ids

    def pool_roles(self) -> list[str]:
        """Per node: "swing"/"stance"/"extensor"/"flexor" for pool motor neurons, "" otherwise."""
        return [MN_POOL_ROLES.get(pool, "") for pool in self.mn_pool]


@dataclass(frozen=True)
class InterfaceEdge:
    """An edge between two networks (local node indices): coordination <-> joint, or hip <-> knee."""

    src_net: str
    src_index: int
    dst_net: str
    dst_index: int
    weight: float


def _edge_counts(edges: list[InterfaceEdge]) -> dict:
    pairs: dict[str, int] = {}
    for e in edges:
        key = f"{e.src_net}->{e.dst_net}"
        pairs[key] = pairs.get(key, 0) + 1
    return {"edges": len(edges), "synapses": int(round(sum(e.weight for e in edges))), "pairs": pairs}


@dataclass(frozen=True, eq=False)
class WalkerWiring:
    """Joint networks `hip_<leg>`/`knee_<leg>` in leg order, the coordination network and their edges.

    hip_knee_edges: every joint -> joint edge inside a walker leg, whatever `hip_knee` says; the controller
        adds them (as delayed edges) only when `hip_knee == "delayed"` (`delayed_edges()`).
    mirrored: walker leg -> the walker leg whose networks it copies (empty: no mirrored legs).
    """

    joints: dict[str, Subgraph]
    coordination: Subgraph
    interface_edges: list[InterfaceEdge]
    leg_neuropils: dict[int, str]
    k_hops: int
    min_weight: float
    dropped: dict[str, int]
    source: str = ""
    synthetic: bool = False
    hip_knee: str = "drop"
    hip_knee_edges: list[InterfaceEdge] = field(default_factory=list)
    mirrored: dict[int, int] = field(default_factory=dict)

    def networks(self) -> dict[str, Subgraph]:
        return {**self.joints, COORDINATION: self.coordination}

    def kept_hip_knee_edges(self) -> list[InterfaceEdge]:
        return list(self.hip_knee_edges) if self.hip_knee == "delayed" else []

    def delayed_edges(self) -> list[InterfaceEdge]:
        """Every between-network edge the controller wires (one tick delay each): interface + kept hip-knee."""
        return list(self.interface_edges) + self.kept_hip_knee_edges()

    def summary(self) -> dict:
        """Counts for the CLI: neurons/edges per network, interface and hip-knee edges, what was left out."""
        to_coord = sum(1 for e in self.interface_edges if e.dst_net == COORDINATION)
        joints = {}
        for name, sub in self.joints.items():
            joints[name] = {
                "neuropil": self.leg_neuropils[leg_of(name)],
                "mirror_of": sub.mirror_of,
                "neurons": sub.n_nodes,
                "motor_neurons": int(sub.is_motor.sum()),
                "interneurons": int((~sub.is_motor).sum()),
                "edges": sub.n_edges,
                "synapses": int(sub.adjacency.sum()),
                "motor_pools": {p: sub.mn_pool.count(p) for p in dict.fromkeys(q for q in sub.mn_pool if q)},
            }
        return {
            "source": self.source,
            "synthetic": self.synthetic,
            "leg_neuropils": {str(k): v for k, v in self.leg_neuropils.items()},
            "mirrored_legs": {str(k): v for k, v in self.mirrored.items()},
            "assumes_bilateral_symmetry": bool(self.mirrored),
            "k_hops": self.k_hops,
            "min_weight": self.min_weight,
            "joints": joints,
            "coordination": {
                "neurons": self.coordination.n_nodes,
                "edges": self.coordination.n_edges,
                "synapses": int(self.coordination.adjacency.sum()),
            },
            "interface_edges": {
                "total": len(self.interface_edges),
                "joint_to_coordination": to_coord,
                "coordination_to_joint": len(self.interface_edges) - to_coord,
            },
            "hip_knee_edges": {"mode": self.hip_knee, **_edge_counts(self.hip_knee_edges)},
            "dropped": dict(self.dropped),
        }
