"""Connectome wiring + brain config -> the controller spec the actor model is rebuilt from.

The spec is plain data (each BrainRNN's recorded wiring, the delayed interface edges, which network
drives which agent), stored in every checkpoint, so evaluation rebuilds exactly the trained wiring
without re-running the connectome selection.
"""

from __future__ import annotations

from decentral.brain import BrainRNN
from decentral.config import BrainConfig, ConnectomeConfig
from decentral.connectome import WalkerWiring, load_connectome, select_walker_wiring, synthetic_connectome
from decentral.controller.variants import random_same_density, rewire_degree_preserving


def load_wiring(config: ConnectomeConfig) -> WalkerWiring:
    """Load the configured connectome (or the synthetic default) and select the walker's subgraphs."""
    if config.source == "synthetic":
        connectome = synthetic_connectome(seed=config.synthetic_seed, legs=config.synthetic_legs,
                                          min_weight=config.min_weight)
    else:
        connectome = load_connectome(config.source, min_weight=config.min_weight)
    return select_walker_wiring(connectome, dict(config.leg_neuropils), k_hops=config.k_hops,
                                min_weight=config.min_weight)


def coordination_adjacency(wiring: WalkerWiring, variant: str, seed: int):
    adjacency = wiring.coordination.adjacency
    if variant == "rewired":
        return rewire_degree_preserving(adjacency, seed=seed)
    if variant == "random":
        return random_same_density(adjacency, seed=seed)
    return adjacency


def build_controller_spec(brain: BrainConfig, wiring: WalkerWiring, agents: list[str],
                          obs_dims: dict[str, int]) -> dict:
    """One BrainRNN per agent (union order = agent order), then the coordination network if enabled."""
    common = dict(init=brain.init, hidden_init=brain.hidden_init, activation=brain.activation,
                  motor_last=brain.motor_last, coloring=brain.coloring, dale_signs=dict(brain.dale_signs))
    nets = []
    for k, agent in enumerate(agents):
        sub = wiring.joints[agent]
        nets.append(BrainRNN(sub.adjacency, n_inputs=obs_dims[agent], n_outputs=1, is_motor=sub.is_motor,
                             transmitters=list(sub.transmitters), p_in=brain.p_in, seed=brain.seed + k,
                             name=agent, **common))
    delayed_edges: list[tuple[int, int, int, int, float]] = []
    if brain.coordination != "none":
        coord = wiring.coordination
        adjacency = coordination_adjacency(wiring, brain.coordination, seed=brain.seed)
        # The coordination network reads no observation and drives no action directly; it talks to the
        # joint networks only through the (delayed) interface edges.
        nets.append(BrainRNN(adjacency, n_inputs=0, n_outputs=0, is_motor=None,
                             transmitters=list(coord.transmitters), seed=brain.seed + len(agents),
                             name="coordination", **common))
        index = {name: i for i, name in enumerate(agents)}
        index["coordination"] = len(agents)
        delayed_edges = [(index[e.src_net], int(e.src_index), index[e.dst_net], int(e.dst_index), float(e.weight))
                         for e in wiring.interface_edges]
    return {
        "agents": list(agents),
        "agent_net": list(range(len(agents))),
        "networks": [net.wiring() for net in nets],
        "delayed_edges": delayed_edges,
        "coordination": brain.coordination,
    }
