"""Controller specs: the typed contract between the controller builders and the actor models.

A spec is plain data (recorded BrainRNN wirings, delayed edges, MLP sizes), so a checkpoint stores it as a
dict (`to_dict`) and evaluation rebuilds exactly the trained controller from it (`controller_spec_from_dict`),
without re-running the connectome selection. One dataclass per controller kind, subclassing `ControllerSpec`;
each names the rsl_rl actor class that builds it (`actor_class`, given to rsl_rl by class name). The spec class
of a kind is read from the controller registry (`decentral.controller.registry`: each entry carries its spec),
so a new controller adds nothing here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

from decentral.registries import registered_entry, registered_names


@dataclass(frozen=True)
class ControllerSpec:
    """Base of every controller spec: plain data a checkpoint stores (`to_dict`) and the actor is built from."""

    kind: ClassVar[str]
    """The name stored in checkpoints (the registered controller's name)."""
    actor_class: ClassVar[str]
    """`"module:Class"` of the rsl_rl actor built from this spec."""
    agents: list[str]
    """Agents in action order."""

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, **dataclasses.asdict(self)}

    def __getitem__(self, key: str) -> Any:
        """Read access by key, as for the plain-dict specs that checkpoints store."""
        if key == "kind":
            return self.kind
        return getattr(self, key)


@dataclass(frozen=True)
class BrainRNNControllerSpec(ControllerSpec):
    """The decentral controller: one BrainRNN per agent (union order = agent order), then coordination."""

    kind: ClassVar[str] = "decentral"
    actor_class: ClassVar[str] = "decentral.models.decentral_actor:DecentralActor"
    agent_net: list[int] = field(default_factory=list)
    """Union index of the network that drives each agent."""
    networks: list[dict] = field(default_factory=list)
    """Each network's `BrainRNN.wiring()`."""
    delayed_edges: list[tuple[int, int, int, int, float]] = field(default_factory=list)
    """(src_net, src_node, dst_net, dst_node, synapse count): one-tick delayed edges between networks."""
    coordination: str = "connectome"
    """The `brain.coordination` variant the wiring was built with."""
    shared_nets: list[int] = field(default_factory=list)
    """Per union slot, the slot whose network (parameters) it uses; empty: every slot has its own. A bilateral
    controller (`brain.bilateral`) maps leg 1's hip and knee slots to leg 0's."""
    delayed_ties: list[int] = field(default_factory=list)
    """Per delayed edge, the edge whose weight it uses (`BrainRNNUnion`); empty: none tied."""


@dataclass(frozen=True)
class JointMLPControllerSpec(ControllerSpec):
    """The `mlp_per_joint` ablation: one MLP per agent, sized like that joint's BrainRNN."""

    kind: ClassVar[str] = "mlp_per_joint"
    actor_class: ClassVar[str] = "decentral.models.joint_mlp_actor:JointMLPActor"
    hidden_dims: dict[str, list[int]] = field(default_factory=dict)
    parameter_budget: dict[str, int] = field(default_factory=dict)
    """Trainable parameters of the BrainRNN each MLP is sized against."""
    activation: str = "tanh"


def spec_kinds() -> dict[str, type[ControllerSpec]]:
    """Spec kind -> spec class, from the registered controllers (those that have a spec)."""
    entries = [registered_entry("brain.controller", name) for name in registered_names("brain.controller")]
    return {entry.spec.kind: entry.spec for entry in entries if entry.spec is not None}


def controller_spec_from_dict(data: dict | ControllerSpec | None) -> ControllerSpec | None:
    """The typed spec of a checkpoint's dict (older checkpoints have no `kind`: MLP sizes meant the MLP)."""
    if data is None or isinstance(data, ControllerSpec):
        return data
    data = dict(data)
    kind = data.pop("kind", "mlp_per_joint" if "hidden_dims" in data else "decentral")
    kinds = spec_kinds()
    if kind not in kinds:
        raise ValueError(f"unknown controller spec kind {kind!r}; expected one of {sorted(kinds)}")
    data.pop("actor_class", None)
    cls = kinds[kind]
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{key: value for key, value in data.items() if key in names})
