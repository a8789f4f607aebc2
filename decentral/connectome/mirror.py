"""Mirrored walker legs: give a walker leg a copy of another walker leg's joint networks.

Used when two walker legs map to one fly leg neuropil (the real MANC excerpt has only T1 left): the second
leg's hip and knee networks are copies of the first leg's (same neurons, edges and synapse counts, node ids
negated so they never collide), and every edge between a copied network and another network is copied with
it: the coordination network's interface edges reach both copies with the same weights, and the hip-knee
edges of the leg are repeated inside the copy. This assumes bilateral symmetry (the other side's leg is
wired like the mirror image of this one), which MANC supports only approximately.
"""

from __future__ import annotations

import dataclasses

from decentral.connectome.wiring import InterfaceEdge, Subgraph, leg_of


def _renamed(edges: list[InterfaceEdge], rename: dict[str, str]) -> list[InterfaceEdge]:
    """Copies of the edges that touch a renamed network, with that end (or both ends) renamed."""
    return [dataclasses.replace(e, src_net=rename.get(e.src_net, e.src_net), dst_net=rename.get(e.dst_net, e.dst_net))
            for e in edges if e.src_net in rename or e.dst_net in rename]


def add_mirrored_legs(
    joints: dict[str, Subgraph],
    interface_edges: list[InterfaceEdge],
    hip_knee_edges: list[InterfaceEdge],
    mirrored: dict[int, int],
) -> tuple[dict[str, Subgraph], list[InterfaceEdge], list[InterfaceEdge]]:
    """For every `leg -> original` in `mirrored`, add copies of the original leg's joint networks as `leg`.

    Returns the joints in walker-leg order (hip before knee within a leg, as given), and the interface and
    hip-knee edges with the copies' edges appended.
    """
    joints = dict(joints)
    interface_edges, hip_knee_edges = list(interface_edges), list(hip_knee_edges)
    for leg, original in sorted(mirrored.items()):
        rename = {name: f"{name.rsplit('_', 1)[0]}_{leg}" for name in joints if leg_of(name) == original}
        if not rename:
            raise ValueError(f"walker leg {leg} mirrors leg {original}, which has no joint networks")
        for name, copy_name in rename.items():
            joints[copy_name] = dataclasses.replace(joints[name], name=copy_name, mirror_of=name)
        interface_edges += _renamed(interface_edges, rename)
        hip_knee_edges += _renamed(hip_knee_edges, rename)
    order = sorted(joints, key=lambda name: (leg_of(name), list(joints).index(name)))
    return {name: joints[name] for name in order}, interface_edges, hip_knee_edges
