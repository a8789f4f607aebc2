"""Linear schedules over a run's budget: the learning rate, the clip range and the action std.

A value annealed from `start` to `end` is `start + (end - start) * done / total` at the start of the iteration
after `done` of `total` iterations (the first iteration uses `start`; like Stable-Baselines3's `progress_remaining`,
the last is one step short of `end`, so an end of 0 never stops learning before the last update). Each value is a
function of the iteration alone, so a resumed run continues the same schedule without saving any state.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


def linear(start: float, end: float, done: int, total: int) -> float:
    """`start` after 0 of `total` iterations, moving linearly toward `end` (reached after `total`)."""
    fraction = min(max(done / total, 0.0), 1.0) if total > 0 else 1.0
    return start + (end - start) * fraction


@dataclass(frozen=True)
class Annealing:
    """Which of the learning rate, clip range and action std follow a linear schedule: (start, end) or None."""

    learning_rate: tuple[float, float] | None = None
    clip_param: tuple[float, float] | None = None
    noise_std: tuple[float, float] | None = None

    @classmethod
    def from_config(cls, ppo) -> "Annealing":
        """From a `PPOConfig`: `schedule: linear`, `clip_schedule: linear`, `noise_std_schedule: linear`."""
        return cls(
            learning_rate=(ppo.learning_rate, ppo.learning_rate_final) if ppo.schedule == "linear" else None,
            clip_param=(ppo.clip_param, ppo.clip_param_final) if ppo.clip_schedule == "linear" else None,
            noise_std=(ppo.init_noise_std, ppo.noise_std_final) if ppo.noise_std_schedule == "linear" else None,
        )

    @property
    def any(self) -> bool:
        return any(v is not None for v in (self.learning_rate, self.clip_param, self.noise_std))

    def apply(self, alg, done: int, total: int) -> None:
        """Set `alg`'s values for the iteration after `done` of `total` (before its rollout)."""
        if self.learning_rate is not None:
            alg.learning_rate = linear(*self.learning_rate, done, total)
            for group in alg.optimizer.param_groups:
                group["lr"] = alg.learning_rate
        if self.clip_param is not None:
            alg.clip_param = linear(*self.clip_param, done, total)
        if self.noise_std is not None:
            set_std(alg.actor.distribution, linear(*self.noise_std, done, total))


@torch.no_grad()
def set_std(distribution, std: float) -> None:
    """Every action dimension's std of rsl_rl's `GaussianDistribution` to `std` (its std or log-std parameter)."""
    if distribution.std_type == "scalar":
        distribution.std_param.fill_(std)
    else:
        distribution.log_std_param.fill_(float(torch.log(torch.tensor(std))))
