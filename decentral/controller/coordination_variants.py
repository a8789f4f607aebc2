"""The values of `brain.coordination`: one function per variant, registered by name.

A variant takes the walker's wiring (joint subgraphs, coordination subgraph, interface edges) and a seed,
and returns the wiring the controller is built from (`dataclasses.replace` of it, so fields it does not
touch pass through). `coordination=None` means no coordination network. Config validation reads the names
from `COORDINATION_VARIANTS`, and `keeps` / `destroys` are what docs/reference/coordination-variants.md shows (generated from them).

Adding a variant is one function in this file:

    @coordination_variant("my_variant", keeps="...", destroys="...")
    def my_variant(wiring: WalkerWiring, seed: int) -> WalkerWiring:
        return dataclasses.replace(wiring, coordination=..., interface_edges=...)

plus its line `my_variant: {brain.coordination: my_variant}` in `configs/ablation_coordination.yaml`.

The "pathway" of the rewired/random variants is the coordination network's internal edges plus every
interface edge to and from the joint networks (on the synthetic default: 79 + 1,109 edges). Hip-knee edges
(`connectome.hip_knee_edges: delayed`) are not on it; only `rewired_all` rewires them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from decentral.connectome.wiring import COORDINATION, InterfaceEdge, Subgraph, WalkerWiring, leg_of
from decentral.controller.variants import (random_block, random_same_density, rewire_degree_preserving,
                                           rewire_edge_list)
from decentral.errors import UserError
from decentral.registries import registry

VariantFunction = Callable[[WalkerWiring, int], WalkerWiring]


@dataclass(frozen=True)
class CoordinationVariant:
    name: str
    apply: VariantFunction
    keeps: str
    destroys: str


COORDINATION_VARIANTS: dict[str, CoordinationVariant] = registry("brain.coordination")


def coordination_variant(name: str, *, keeps: str, destroys: str) -> Callable[[VariantFunction], VariantFunction]:
    """Register `function` as the `brain.coordination` value `name`."""

    def register(function: VariantFunction) -> VariantFunction:
        COORDINATION_VARIANTS.register(name, CoordinationVariant(name, function, keeps, destroys))
        return function

    return register


def get_coordination_variant(name: str) -> CoordinationVariant:
    if name not in COORDINATION_VARIANTS:
        raise UserError(f"unknown coordination variant {name!r}; expected one of {', '.join(COORDINATION_VARIANTS)}")
    return COORDINATION_VARIANTS[name]


def apply_coordination_variant(name: str, wiring: WalkerWiring, seed: int) -> WalkerWiring:
    return get_coordination_variant(name).apply(wiring, seed)


# --------------------------------------------------------------------------------------------------
# The whole wiring as one edge list over global node ids (joint networks in order, then coordination).


@dataclass
class GlobalGraph:
    nets: list[str]          # network names, index = network id
    offsets: np.ndarray      # first global node id of each network
    net_of: np.ndarray       # network id of each global node
    pre: np.ndarray
    post: np.ndarray
    weight: np.ndarray
    hip_knee: bool           # the wiring's kept hip-knee edges are among the edges

    @classmethod
    def from_wiring(cls, wiring: WalkerWiring, internal: set[str], hip_knee: bool = False) -> GlobalGraph:
        """Edges: the internal edges of the networks named in `internal`, every interface edge, and (if
        `hip_knee`) the hip-knee edges the controller keeps (`connectome.hip_knee_edges: delayed`)."""
        hip_knee = hip_knee and wiring.hip_knee == "delayed"
        subs = wiring.networks()
        nets = list(subs)
        sizes = np.array([subs[n].n_nodes for n in nets])
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        net_of = np.repeat(np.arange(len(nets)), sizes)
        pre, post, weight = [], [], []
        for k, name in enumerate(nets):
            if name in internal:
                i, j = np.nonzero(subs[name].adjacency)
                pre.append(i + offsets[k]), post.append(j + offsets[k]), weight.append(subs[name].adjacency[i, j])
        net_id = {n: k for k, n in enumerate(nets)}
        edges = list(wiring.interface_edges) + (wiring.kept_hip_knee_edges() if hip_knee else [])
        pre.append(np.array([offsets[net_id[e.src_net]] + e.src_index for e in edges], dtype=np.int64))
        post.append(np.array([offsets[net_id[e.dst_net]] + e.dst_index for e in edges], dtype=np.int64))
        weight.append(np.array([e.weight for e in edges], dtype=float))
        return cls(nets, offsets, net_of, np.concatenate(pre).astype(np.int64),
                   np.concatenate(post).astype(np.int64), np.concatenate(weight).astype(float), hip_knee)

    def allowed_blocks(self, joints_internal: bool) -> np.ndarray:
        """Which network -> network blocks an edge may lie in: coordination <-> any joint network and
        coordination -> coordination; a joint network -> itself only if `joints_internal`; hip <-> knee of one
        leg only if the hip-knee edges are among the edges. Never anything else between two joint networks
        (the controller has no such path)."""
        n = len(self.nets)
        c = self.nets.index(COORDINATION)
        allowed = np.zeros((n, n), dtype=bool)
        allowed[c, :] = allowed[:, c] = True
        if joints_internal:
            allowed[np.arange(n), np.arange(n)] = True
        if self.hip_knee:
            for i, a in enumerate(self.nets):
                for j, b in enumerate(self.nets):
                    allowed[i, j] |= a != b and COORDINATION not in (a, b) and leg_of(a) == leg_of(b)
        return allowed

    def to_wiring(self, wiring: WalkerWiring, internal: set[str]) -> WalkerWiring:
        """Back to per-network adjacencies (for the networks in `internal`) and interface edges."""
        subs = wiring.networks()
        src_net, dst_net = self.net_of[self.pre], self.net_of[self.post]
        new_subs: dict[str, Subgraph] = {}
        for k, name in enumerate(self.nets):
            if name not in internal:
                new_subs[name] = subs[name]
                continue
            mask = (src_net == k) & (dst_net == k)
            adjacency = np.zeros_like(subs[name].adjacency)
            adjacency[self.pre[mask] - self.offsets[k], self.post[mask] - self.offsets[k]] = self.weight[mask]
            new_subs[name] = dataclasses.replace(subs[name], adjacency=adjacency)
        cross = src_net != dst_net
        between = [InterfaceEdge(self.nets[s], int(a - self.offsets[s]), self.nets[d], int(b - self.offsets[d]),
                                 float(w))
                   for a, b, s, d, w in zip(self.pre[cross], self.post[cross], src_net[cross], dst_net[cross],
                                            self.weight[cross])]
        between.sort(key=lambda e: (self.nets.index(e.src_net), e.src_index, self.nets.index(e.dst_net),
                                    e.dst_index))
        interface = [e for e in between if COORDINATION in (e.src_net, e.dst_net)]
        hip_knee = [e for e in between if COORDINATION not in (e.src_net, e.dst_net)]
        joints = {name: new_subs[name] for name in wiring.joints}
        changes = dict(joints=joints, coordination=new_subs[COORDINATION], interface_edges=interface)
        if self.hip_knee:
            changes["hip_knee_edges"] = hip_knee
        return dataclasses.replace(wiring, **changes)


def _rewire(wiring: WalkerWiring, seed: int, internal: set[str], joints_internal: bool,
            hip_knee: bool = False) -> WalkerWiring:
    graph = GlobalGraph.from_wiring(wiring, internal, hip_knee)
    graph.post = rewire_edge_list(graph.pre, graph.post, seed=seed, net_of=graph.net_of,
                                  allowed=graph.allowed_blocks(joints_internal))
    return graph.to_wiring(wiring, internal)


# --------------------------------------------------------------------------------------------------
# The variants.


@coordination_variant("connectome", keeps="everything: the real coordination subgraph and interface edges",
                      destroys="nothing")
def real_wiring(wiring: WalkerWiring, seed: int) -> WalkerWiring:
    return wiring


@coordination_variant("none", keeps="the four joint networks as they are",
                      destroys="the coordination network and all its interface edges: the legs are independent")
def no_coordination(wiring: WalkerWiring, seed: int) -> WalkerWiring:
    return dataclasses.replace(wiring, coordination=None, interface_edges=[])


@coordination_variant(
    "rewired",
    keeps=("the joint networks; on the coordination pathway (coordination internal + interface edges): every "
           "neuron's in- and out-degree, hence the edge count of every block (coordination->coordination, "
           "coordination->each joint, each joint->coordination), the synapse counts (travelling with the edges), "
           "no new self-loop or duplicate edge"),
    destroys=("which neurons the pathway connects: which joint networks (and which of their neurons) each "
              "coordination neuron reads from and writes to, and the coordination network's internal topology"),
)
def rewired_pathway(wiring: WalkerWiring, seed: int) -> WalkerWiring:
    return _rewire(wiring, seed, internal={COORDINATION}, joints_internal=False)


@coordination_variant(
    "random",
    keeps=("the joint networks; per block of the pathway (coordination internal, coordination->each joint, each "
           "joint->coordination): the node counts, the edge count and the multiset of synapse counts"),
    destroys="everything else on the pathway: degree sequences, who connects to whom",
)
def random_pathway(wiring: WalkerWiring, seed: int) -> WalkerWiring:
    rng = np.random.default_rng(seed)
    coord = wiring.coordination
    coordination = dataclasses.replace(coord, adjacency=random_same_density(coord.adjacency, rng))
    interface: list[InterfaceEdge] = []
    for name, sub in wiring.joints.items():
        for src_net, dst_net, shape in ((COORDINATION, name, (coord.n_nodes, sub.n_nodes)),
                                        (name, COORDINATION, (sub.n_nodes, coord.n_nodes))):
            weights = np.array([e.weight for e in wiring.interface_edges
                                if e.src_net == src_net and e.dst_net == dst_net], dtype=float)
            for a, b, w in zip(*random_block(weights, shape, rng)):
                interface.append(InterfaceEdge(src_net, int(a), dst_net, int(b), float(w)))
    return dataclasses.replace(wiring, coordination=coordination, interface_edges=interface)


@coordination_variant(
    "rewired_internal",
    keeps=("the joint networks, every interface edge as it is, and on the coordination network's internal edges "
           "every neuron's in- and out-degree and the synapse counts"),
    destroys="only the coordination network's internal topology (79 of the pathway's 1,188 edges on the synthetic default)",
)
def rewired_internal(wiring: WalkerWiring, seed: int) -> WalkerWiring:
    coord = wiring.coordination
    return dataclasses.replace(wiring, coordination=dataclasses.replace(
        coord, adjacency=rewire_degree_preserving(coord.adjacency, seed=seed)))


@coordination_variant(
    "random_internal",
    keeps="the joint networks, every interface edge as it is, and the coordination network's node and edge counts",
    destroys="the coordination network's internal topology and degree sequence (an Erdos-Renyi G(n, m) graph)",
)
def random_internal(wiring: WalkerWiring, seed: int) -> WalkerWiring:
    coord = wiring.coordination
    return dataclasses.replace(wiring, coordination=dataclasses.replace(
        coord, adjacency=random_same_density(coord.adjacency, seed=seed)))


@coordination_variant(
    "rewired_all",
    keeps=("every network's neurons (so each joint network keeps its motor neurons as its outputs and its "
           "observation inputs); every neuron's total in- and out-degree over all its edges (internal, interface "
           "and, when kept, hip-knee), the synapse counts (travelling with the edges), no new self-loop or "
           "duplicate edge, no edge between two joint networks the controller does not connect"),
    destroys=("all wiring beyond the degrees: who connects to whom inside every joint network, inside the "
              "coordination network and between them; edges may move between a joint network's inside and its "
              "interface (or hip-knee) edges, so per-network edge counts change; mirrored legs stop being mirror "
              "images"),
)
def rewired_all(wiring: WalkerWiring, seed: int) -> WalkerWiring:
    return _rewire(wiring, seed, internal=set(wiring.networks()), joints_internal=True, hip_knee=True)
