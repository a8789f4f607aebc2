"""Test helper: a deterministic rollout of a decentral actor over a sequence of observations."""

from __future__ import annotations

import torch
from tensordict import TensorDict


def rollout(actor, sequence: list[TensorDict]) -> torch.Tensor:
    """Action means (T, B, agents) of `actor` ticking through `sequence` from a fresh hidden state."""
    hidden = actor.union.initial_state(sequence[0].batch_size[0])
    actions = []
    with torch.no_grad():
        for obs in sequence:
            mean, hidden = actor.tick(obs, hidden)
            actions.append(mean)
    return torch.stack(actions)
