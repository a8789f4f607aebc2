"""The actor's gradient norm at the first PPO update of a run: how trainable an initialisation is.

An initialisation that makes the recurrent networks chaotic shows up here first: backpropagation through a
rollout of a chaotic network multiplies the gradient at every tick, and with whole 128-step trajectories
(`ppo.bptt_chunk_length: 0`) the first update's norm (before clipping) reaches 1e12-1e16, so clipping to
`ppo.max_grad_norm` leaves a pure direction with no useful size (truncated BPTT shortens the product). `benchmarks/init_gradients.py` prints these norms for every `brain.init`; a test keeps the count-scaled
scheme near the PyTorch one.
"""

from __future__ import annotations

import contextlib
import statistics
from collections.abc import Iterator
from dataclasses import dataclass

import torch

from decentral.config import Config


@dataclass(frozen=True)
class FirstUpdateNorms:
    """Actor gradient norms (before clipping) of the first update's mini-batches, in order."""

    norms: list[float]

    @property
    def first(self) -> float:
        """The first mini-batch's norm: the gradient at the initial parameters, before any step."""
        return self.norms[0]

    @property
    def median(self) -> float:
        return statistics.median(self.norms)

    @property
    def max(self) -> float:
        return max(self.norms)


@contextlib.contextmanager
def recorded_clip_norms(parameters: list[torch.nn.Parameter]) -> Iterator[list[float]]:
    """Record the pre-clip total norm each time `clip_grad_norm_` is called on exactly `parameters`.

    The PPO update clips the actor's and the critic's gradients separately; recording at the clipping call
    measures exactly the gradient that is clipped, whatever the update does before it (frozen agents, ...).
    """
    wanted = {id(p) for p in parameters}
    original = torch.nn.utils.clip_grad_norm_
    norms: list[float] = []

    def recording(params, *args, **kwargs):
        params = list(params)
        norm = original(params, *args, **kwargs)
        if {id(p) for p in params} == wanted:
            norms.append(float(norm))
        return norm

    torch.nn.utils.clip_grad_norm_ = recording
    try:
        yield norms
    finally:
        torch.nn.utils.clip_grad_norm_ = original


def first_update_gradient_norms(config: Config) -> FirstUpdateNorms:
    """Build the run of `config` (no run folder), roll out one iteration and record its update's norms."""
    from decentral.runners.train_runner import DecentralRunner

    runner = DecentralRunner(config, None)
    runner.apply_phase(0)
    runner.alg.train_mode()
    obs = runner.env.get_observations()
    with recorded_clip_norms(list(runner.alg.actor.parameters())) as norms:
        runner.rollout_and_update(obs)
    if not norms:
        raise RuntimeError("the PPO update clipped no actor gradient (is ppo.max_grad_norm unset?)")
    return FirstUpdateNorms(norms)
