"""Test-time lesions of a trained controller: a pathway silenced or cut for the episodes, nothing retrained.

Silencing a pathway of a trained network and measuring the same episodes is a paired comparison (same run, same
seeds, same bodies): it answers "does this network use that pathway?" with a few seeds, where comparing separately
trained variants needs many. Each lesion is one function registered under its name in `LESIONS`; it returns a
context manager that changes the policy for the duration of the block and restores it after.

- `coordination_silenced`: every edge from the coordination network into the joint networks is zeroed, so what
  the joint networks receive from it is exactly zero (the coordination network's state reaches nothing else;
  this is also what cutting every coordination -> joint edge does);
- `coordination_deafened`: every edge from the joint networks into the coordination network is zeroed (it runs
  on, blind to the legs, and still writes into them);
- `<agent>_silenced` (hip_0, knee_0, hip_1, knee_1): that joint's action is held at 0 and, in a BrainRNN
  controller, its network's edges into the other networks are zeroed;
- `legs_swapped`: leg 0's networks (with their observation normalisers) read leg 1's observations and drive leg 1,
  and the other way round; the coordination network stays wired to the same networks.

A lesion that needs a pathway the controller lacks (a coordination network, per-joint networks) is a
`UserError` naming the checkpoint and what it has.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import numpy as np
import torch

from decentral.brain import BrainRNNUnion
from decentral.errors import UserError
from decentral.evaluation.network_trace import union_of
from decentral.assembly.policy import TrainedPolicy
from envs.joint_walker import AGENTS
from envs.joint_walker.spec import LEG_SWAP

Lesion = Callable[[TrainedPolicy], contextlib.AbstractContextManager]
LESIONS: dict[str, Lesion] = {}
INTACT = "intact"


def register_lesion(name: str) -> Callable[[Lesion], Lesion]:
    def add(function: Lesion) -> Lesion:
        LESIONS[name] = function
        return function
    return add


def coordination_nets(policy: TrainedPolicy, lesion: str) -> tuple[BrainRNNUnion, list[int]]:
    """The union and its coordination networks (those that drive no agent); a UserError if there are none."""
    union = union_of(policy, f"lesion `{lesion}`")
    agent_nets = set(policy.actor.agent_net)
    coordination = [k for k in range(len(union.nets)) if k not in agent_nets]
    if not coordination or not union.delayed_edges:
        raise UserError(f"lesion `{lesion}` needs a coordination network; {policy.checkpoint} has none "
                        f"(brain.coordination: {policy.config.brain.coordination})")
    return union, coordination


@contextlib.contextmanager
def zeroed_delayed_edges(union: BrainRNNUnion, mask: np.ndarray) -> Iterator[None]:
    """Zero the delayed (inter-network) edges where `mask` is True inside the block."""
    saved = union.delayed_weight.detach().clone()
    with torch.no_grad():
        union.delayed_weight[torch.as_tensor(mask, dtype=torch.bool)] = 0.0
    try:
        yield
    finally:
        with torch.no_grad():
            union.delayed_weight.copy_(saved)


def _edge_columns(union: BrainRNNUnion) -> tuple[np.ndarray, np.ndarray]:
    edges = np.asarray(union.delayed_edges, dtype=np.float64).reshape(-1, 5)
    return edges[:, 0].astype(int), edges[:, 2].astype(int)


@register_lesion("coordination_silenced")
def coordination_silenced(policy: TrainedPolicy) -> contextlib.AbstractContextManager:
    union, coordination = coordination_nets(policy, "coordination_silenced")
    src, dst = _edge_columns(union)
    return zeroed_delayed_edges(union, np.isin(src, coordination) & ~np.isin(dst, coordination))


@register_lesion("coordination_deafened")
def coordination_deafened(policy: TrainedPolicy) -> contextlib.AbstractContextManager:
    union, coordination = coordination_nets(policy, "coordination_deafened")
    src, dst = _edge_columns(union)
    return zeroed_delayed_edges(union, ~np.isin(src, coordination) & np.isin(dst, coordination))


@contextlib.contextmanager
def _patched_act(policy: TrainedPolicy, act: Callable) -> Iterator[None]:
    policy.act = act  # an instance attribute shadows the method for the block
    try:
        yield
    finally:
        del policy.act


def _require_per_agent(policy: TrainedPolicy, lesion: str) -> None:
    if not policy.multi_agent:
        raise UserError(f"lesion `{lesion}` needs per-joint networks; {policy.checkpoint} is the single-agent "
                        f"`{policy.config.brain.controller}` controller")


def _joint_silenced(agent: str) -> Lesion:
    index = AGENTS.index(agent)

    @contextlib.contextmanager
    def lesion(policy: TrainedPolicy):
        _require_per_agent(policy, f"{agent}_silenced")
        original = policy.act

        def act(obs, state, reference_actions):
            actions = original(obs, state, reference_actions)
            actions[..., index] = 0.0  # one episode's (4,) or a batch's (N, 4)
            return actions

        with contextlib.ExitStack() as stack:
            union = getattr(policy.actor, "union", None)
            if isinstance(union, BrainRNNUnion) and union.delayed_edges:
                src, _ = _edge_columns(union)
                stack.enter_context(zeroed_delayed_edges(union, src == policy.actor.agent_net[index]))
            stack.enter_context(_patched_act(policy, act))
            yield
    return lesion


for _agent in AGENTS:
    register_lesion(f"{_agent}_silenced")(_joint_silenced(_agent))

_MIRROR = list(LEG_SWAP)  # hip_0 <-> hip_1, knee_0 <-> knee_1


@register_lesion("legs_swapped")
@contextlib.contextmanager
def legs_swapped(policy: TrainedPolicy):
    _require_per_agent(policy, "legs_swapped")
    original = policy.act
    agents = list(AGENTS)

    def act(obs, state, reference_actions):
        swapped = {agents[i]: obs[agents[_MIRROR[i]]] for i in range(len(agents))}  # leg 0's nets see leg 1
        return original(swapped, state, reference_actions[..., _MIRROR])[..., _MIRROR]  # and drive it

    with _patched_act(policy, act):
        yield


def lesion_names(policy: TrainedPolicy) -> list[str]:
    """The lesions that apply to this policy's controller, in registry order."""
    names = []
    for name, lesion in LESIONS.items():
        try:
            with lesion(policy):
                pass
        except UserError:
            continue
        names.append(name)
    return names


def lesioned(policy: TrainedPolicy, name: str) -> contextlib.AbstractContextManager:
    """The named lesion's context manager (`intact`: no change); a UserError for an unknown name."""
    if name == INTACT:
        return contextlib.nullcontext()
    if name not in LESIONS:
        raise UserError(f"unknown lesion {name!r}; expected one of {', '.join([INTACT, *LESIONS])}")
    return LESIONS[name](policy)
