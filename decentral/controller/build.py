"""Connectome wiring + brain config -> the controller spec the actor model is rebuilt from.

The spec is plain data (each BrainRNN's recorded wiring, the delayed interface edges, which network
drives which agent), stored in every checkpoint, so evaluation rebuilds exactly the trained wiring
without re-running the connectome selection.
"""

from __future__ import annotations

from decentral.brain import BrainRNN
from decentral.config import BrainConfig, ConnectomeConfig
from decentral.connectome import WalkerWiring, select_walker_wiring
from decentral.connectome.sources import ConnectomeRequest, open_connectome
from decentral.controller.coordination_variants import apply_coordination_variant
from decentral.controller.spec import BrainRNNControllerSpec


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
    """One BrainRNN per agent (union order = agent order), then the coordination network if enabled."""
    common = dict(init=brain.init, hidden_init=brain.hidden_init, activation=brain.activation,
                  motor_last=brain.motor_last, coloring=brain.coloring, dale_signs=dict(brain.dale_signs))
    # The `brain.coordination` variant (coordination_variants.py) may rewire any part of the wiring.
    wiring = apply_coordination_variant(brain.coordination, wiring, seed=brain.seed)
    nets = []
    for k, agent in enumerate(agents):
        sub = wiring.joints[agent]
        nets.append(BrainRNN(sub.adjacency, n_inputs=obs_dims[agent], n_outputs=1, is_motor=sub.is_motor,
                             transmitters=list(sub.transmitters), p_in=brain.p_in, seed=brain.seed + k,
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
    return BrainRNNControllerSpec(agents=list(agents), agent_net=list(range(len(agents))),
                                  networks=[net.wiring() for net in nets], delayed_edges=delayed_edges,
                                  coordination=brain.coordination)
