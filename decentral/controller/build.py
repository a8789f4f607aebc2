"""Connectome wiring + brain config -> the controller spec the actor model is rebuilt from.

The spec is plain data (each BrainRNN's recorded wiring, the delayed interface edges, which network
drives which agent), stored in every checkpoint, so evaluation rebuilds exactly the trained wiring
without re-running the connectome selection.
"""

from __future__ import annotations

import numpy as np

from decentral.brain import BrainRNN
from decentral.config import BrainConfig, ConnectomeConfig
from decentral.connectome import WalkerWiring, select_walker_wiring
from decentral.connectome.sources import ConnectomeRequest, open_connectome
from decentral.controller.coordination_variants import apply_coordination_variant
from decentral.controller.spec import BrainRNNControllerSpec
from decentral.errors import UserError


def load_wiring(config: ConnectomeConfig) -> WalkerWiring:
    """Load the configured connectome (or the synthetic default) and select the walker's subgraphs."""
    connectome = open_connectome(ConnectomeRequest(config.source, min_weight=config.min_weight,
                                                   synthetic_seed=config.synthetic_seed,
                                                   synthetic_legs=config.synthetic_legs))
    return select_walker_wiring(connectome, dict(config.leg_neuropils), k_hops=config.k_hops,
                                min_weight=config.min_weight, mirror=config.mirror, hip_knee=config.hip_knee_edges)


def hip_knee_delayed_edges(wiring: WalkerWiring, agents: list[str]) -> list[tuple[int, int, int, int, float]]:
    """The leg's hip <-> knee edges as one-tick delayed union edges when `connectome.hip_knee_edges` is
    `delayed` (none for `drop`). Like the interface edges they are trainable and take their source network's
    init and Dale sign (`BrainRNNUnion`); they do not depend on the coordination network."""
    index = {name: i for i, name in enumerate(agents)}
    return [(index[e.src_net], int(e.src_index), index[e.dst_net], int(e.dst_index), float(e.weight))
            for e in wiring.kept_hip_knee_edges()]


def build_controller_spec(brain: BrainConfig, wiring: WalkerWiring, agents: list[str],
                          obs_dims: dict[str, int]) -> BrainRNNControllerSpec:
    """One BrainRNN per agent (union order = agent order), then the coordination network if enabled.

    With `brain.bilateral`, leg 1's joint slots share leg 0's networks and every delayed edge of leg 1 is tied
    to its leg-0 mirror (`bilateral_ties`), so the controller is one hip and one knee network used by both legs.
    """
    mirror = bilateral_slots(wiring, agents) if brain.bilateral else {}
    common = dict(init=brain.init, hidden_init=brain.hidden_init, activation=brain.activation,
                  motor_last=brain.motor_last, coloring=brain.coloring, dale_signs=dict(brain.dale_signs))
    # The `brain.coordination` variant (coordination_variants.py) may rewire any part of the wiring.
    wiring = apply_coordination_variant(brain.coordination, wiring, seed=brain.seed)
    nets = []
    for k, agent in enumerate(agents):
        sub = wiring.joints[agent]
        # A shared slot is built with its twin's seed, so its recorded wiring (input nodes included) is the twin's.
        seed = brain.seed + agents.index(mirror.get(agent, agent))
        nets.append(BrainRNN(sub.adjacency, n_inputs=obs_dims[agent], n_outputs=1, is_motor=sub.is_motor,
                             transmitters=list(sub.transmitters), p_in=brain.p_in, seed=seed,
                             name=agent, **common))
    delayed_edges: list[tuple[int, int, int, int, float]] = []
    if wiring.coordination is not None:
        coord = wiring.coordination
        # The coordination network reads no observation and drives no action directly; it talks to the
        # joint networks only through the (delayed) interface edges.
        nets.append(BrainRNN(coord.adjacency, n_inputs=0, n_outputs=0, is_motor=None,
                             transmitters=list(coord.transmitters), seed=brain.seed + len(agents),
                             name="coordination", **common))
        index = {name: i for i, name in enumerate(agents)}
        index["coordination"] = len(agents)
        delayed_edges = [(index[e.src_net], int(e.src_index), index[e.dst_net], int(e.dst_index), float(e.weight))
                         for e in wiring.interface_edges]
    delayed_edges += hip_knee_delayed_edges(wiring, agents)
    shared, ties = bilateral_ties(mirror, agents, len(nets), delayed_edges) if mirror else ([], [])
    return BrainRNNControllerSpec(agents=list(agents), agent_net=list(range(len(agents))),
                                  networks=[net.wiring() for net in nets], delayed_edges=delayed_edges,
                                  coordination=brain.coordination, shared_nets=shared, delayed_ties=ties)


def bilateral_slots(wiring: WalkerWiring, agents: list[str]) -> dict[str, str]:
    """Leg 1's joint -> the leg-0 joint whose network it shares; a `UserError` unless the two legs are wired alike.

    Alike means the same subgraph (neurons' edges, synapse counts, motor flags, transmitters), which is what
    `connectome.mirror` gives when both legs map to one neuropil."""
    mirror = {}
    for agent in agents:
        joint, leg = agent.rsplit("_", 1)
        if leg != "1":
            continue
        twin, a, b = f"{joint}_0", wiring.joints[agent], wiring.joints[f"{joint}_0"]
        alike = (a.adjacency.shape == b.adjacency.shape and np.array_equal(a.adjacency, b.adjacency)
                 and np.array_equal(a.is_motor, b.is_motor) and list(a.transmitters) == list(b.transmitters))
        if not alike:
            raise UserError(
                f"`brain.bilateral: true` shares one network between {twin} and {agent}, but their connectome "
                f"subgraphs differ ({b.adjacency.shape[0]} and {a.adjacency.shape[0]} neurons); map both legs to one "
                f"neuropil with `connectome.mirror: true` (e.g. `connectome.leg_neuropils: "
                f"{{0: LegNpT1_L, 1: LegNpT1_L}}`, configs/bilateral.yaml)")
        mirror[agent] = twin
    return mirror


def bilateral_ties(mirror: dict[str, str], agents: list[str], n_nets: int,
                   delayed_edges: list[tuple[int, int, int, int, float]]) -> tuple[list[int], list[int]]:
    """(shared slot per slot, tied edge per delayed edge) of a bilateral controller.

    Leg swap maps each leg-1 slot to its leg-0 twin and the other way round (coordination maps to itself); a
    delayed edge that touches leg 1 is tied to its image under the swap, which must be an edge with the same
    synapse count (the mirrored wiring copies every interface and hip-knee edge)."""
    index = {name: i for i, name in enumerate(agents)}
    swap = list(range(n_nets))
    for copy, twin in mirror.items():
        swap[index[copy]], swap[index[twin]] = index[twin], index[copy]
    shared = [index[mirror[agents[k]]] if k < len(agents) and agents[k] in mirror else k for k in range(n_nets)]
    position = {tuple(e[:4]): i for i, e in enumerate(delayed_edges)}
    ties = []
    for i, (a, src, b, dst, count) in enumerate(delayed_edges):
        image = position.get((swap[a], src, swap[b], dst))
        if image is None or delayed_edges[image][4] != count:
            raise UserError(f"`brain.bilateral: true` needs leg-swap symmetric wiring, but the delayed edge "
                            f"{_slot_name(a, agents)}[{src}] -> {_slot_name(b, agents)}[{dst}] has no mirror image "
                            f"with the same synapse count; use `connectome.mirror: true` with a coordination variant "
                            f"that keeps the interface edges (`connectome` or `none`)")
        ties.append(min(i, image))  # an edge and its image share the weight of the first of the two
    return shared, ties


def _slot_name(net: int, agents: list[str]) -> str:
    return agents[net] if net < len(agents) else "coordination"
