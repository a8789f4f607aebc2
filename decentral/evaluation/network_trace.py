"""Evaluation episodes that record every BrainRNN node, optionally with some nodes silenced (clamped to 0).

A node's state reaches the rest of the controller only through its outgoing weights (edges of its network,
delayed interface edges, readout). Silencing a node sets those weights to zero for the episode and its
recorded state to zero, which is exactly clamping its state to 0 as far as every other node and the actions
are concerned (whatever the activation function; a tanh node cannot be driven to exactly 0 by an input).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import torch

from decentral.assembly.policy import TrainedPolicy
from decentral.brain import BrainRNNUnion
from decentral.errors import UserError
from decentral.evaluation.rollout import run_episodes


@dataclass
class NetworkTrace:
    """One episode: every node's state after each step (union order), what the walker did, the return."""

    hidden: np.ndarray  # (T, H) node states, union order (see `BrainRNNUnion.node_offsets`)
    actions: np.ndarray  # (T, 4) actions applied (clipped; frozen agents hold their fixed action)
    joint_angles: np.ndarray  # (T, 4) gym observation units (knee angles + 1), after the step
    joint_speeds: np.ndarray  # (T, 4)
    contacts: np.ndarray  # (T, 2) ground contact of leg 0 and leg 1 after the step
    native_return: float

    @property
    def length(self) -> int:
        return len(self.actions)


def union_of(policy: TrainedPolicy, purpose: str = "network inspection") -> BrainRNNUnion:
    """The policy's BrainRNN union; a UserError saying that `purpose` needs one where the controller has none."""
    union = getattr(policy.actor, "union", None)
    if not isinstance(union, BrainRNNUnion):
        raise UserError(f"{purpose} needs a BrainRNN controller (brain.controller: decentral); {policy.checkpoint} "
                        f"is a `{policy.config.brain.controller}` controller")
    return union


@contextlib.contextmanager
def silenced(union: BrainRNNUnion, nodes: dict[int, list[int]]):
    """Zero every outgoing weight of `nodes` ({network index: local node indices}) inside the block."""
    saved = []
    with torch.no_grad():
        for k, local in nodes.items():
            if not len(local):
                continue
            net = union.nets[k]
            mute = torch.zeros(net.n_nodes, dtype=torch.bool)
            mute[list(local)] = True
            edges = mute[net.edge_index[0]]
            readout = mute[torch.as_tensor(net.output_nodes)]
            saved += [(net.edge_weight, net.edge_weight.detach().clone()),
                      (net.readout_weight, net.readout_weight.detach().clone())]
            net.edge_weight[edges] = 0.0
            net.readout_weight[:, readout] = 0.0
        if union.delayed_edges and any(len(v) for v in nodes.values()):
            mute_delayed = torch.tensor([src_node in set(nodes.get(src_net, ())) for src_net, src_node, *_ in
                                         union.delayed_edges])
            saved.append((union.delayed_weight, union.delayed_weight.detach().clone()))
            union.delayed_weight[mute_delayed] = 0.0
    try:
        yield
    finally:
        with torch.no_grad():
            for parameter, value in saved:
                parameter.copy_(value)


def record_episodes(policy: TrainedPolicy, seeds: list[int],
                    silence: dict[int, list[int]] | None = None) -> list[NetworkTrace]:
    """Deterministic episodes on `seeds` (the batched evaluation, `decentral.evaluation.rollout.run_episodes`: the
    same episodes as `decentral evaluate`), recording every node's state after each step."""
    union = union_of(policy)
    zeroed = np.concatenate([np.asarray(v, dtype=np.int64) + union.node_offsets[k]
                             for k, v in (silence or {}).items()] + [np.zeros(0, dtype=np.int64)])
    seeds = [int(s) for s in seeds]
    steps: list[np.ndarray] = []

    def record(start: int, running: np.ndarray) -> None:
        h = policy.actor.hidden_state
        if zeroed.size:
            h[..., zeroed] = 0.0  # the silenced nodes' own (now uninfluential) states, for the record
        steps.append(h.reshape(len(seeds), -1).numpy().copy())

    with silenced(union, silence or {}):
        episodes = run_episodes(policy, seeds, batch=max(1, len(seeds)), on_step=record)
    hidden = np.stack(steps, axis=1) if steps else np.zeros((len(seeds), 0, 0))  # (episodes, steps, H)
    return [NetworkTrace(hidden=hidden[j, :episode.length], actions=episode.actions,
                         joint_angles=episode.joint_angles, joint_speeds=episode.joint_speeds,
                         contacts=episode.contacts, native_return=episode.native_return)
            for j, episode in enumerate(episodes)]


def record_episode(policy: TrainedPolicy, seed: int, silence: dict[int, list[int]] | None = None) -> NetworkTrace:
    """One deterministic episode (as `decentral evaluate` runs it), recording every node's state."""
    return record_episodes(policy, [seed], silence)[0]
