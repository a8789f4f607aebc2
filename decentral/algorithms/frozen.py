"""Frozen agents: what belongs to an agent that does not learn stays bit-for-bit as it is during an update.

An agent "belongs" its own network's parameters (`agent_parameters`), its entries of shared parameters
(`agent_parameter_entries`: its action-std entry, the delayed edges ending in its network) and its
observation normaliser (`agent_buffers`, left alone by `update_normalization(obs, learning)`).
What a frozen agent *does* (its fixed action) is `decentral.frozen_actions.hold_frozen_actions`, used by the training
environment and by evaluation. Dropping gradients is not enough for the shared entries: Adam's momentum from an earlier phase would still
move them, so their values are also written back after every optimiser step.
"""

from __future__ import annotations

import torch

from decentral.models.per_agent_actor import PerAgentActor


class FrozenAgents:
    """Holds the frozen agents of one update: drops their gradients and restores their shared entries."""

    def __init__(self, actor, learning: torch.Tensor) -> None:
        self.agents = (~learning.bool()).nonzero().flatten().tolist()
        if self.agents and not isinstance(actor, PerAgentActor):
            raise ValueError(f"freezing agents needs a per-agent actor, got {type(actor).__name__}")
        self.parameters = [p for a in self.agents for p in actor.agent_parameters(a)]
        self.entries = [(p, mask, p.detach()[mask].clone()) for a in self.agents
                        for p, mask in actor.agent_parameter_entries(a) if bool(mask.any())]

    def drop_gradients(self) -> None:
        """Before clipping: no gradient reaches a frozen agent, not even through other agents' losses."""
        for param in self.parameters:
            param.grad = None  # Adam skips parameters without a gradient, momentum included
        for param, mask, _ in self.entries:
            if param.grad is not None:
                param.grad[mask] = 0.0

    @torch.no_grad()
    def restore_entries(self) -> None:
        """After the optimiser step: shared entries back to their values at the start of the update."""
        for param, mask, value in self.entries:
            param[mask] = value
