"""What every per-agent actor shares: per-agent observation normalisers and a Gaussian action head.

The accessors mirror rsl_rl's `MLPModel` (`output_mean`, `get_output_log_prob`, `update_normalization`,
...), which is the interface rsl_rl's PPO calls on an actor.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.modules import EmpiricalNormalization
from rsl_rl.modules.distribution import GaussianDistribution, HeteroscedasticGaussianDistribution
from rsl_rl.utils import resolve_class
from tensordict import TensorDict


class PerAgentActor(nn.Module):
    """Base class: `agents` in action order, one normaliser per agent, a distribution over all actions."""

    def __init__(self, obs: TensorDict, agents: list[str], output_dim: int, obs_normalization: bool,
                 distribution_cfg: dict | None) -> None:
        super().__init__()
        self.agents = list(agents)
        self.obs_dims = [obs[a].shape[-1] for a in self.agents]
        # Per-agent normalisers: normalising jointly would be a path from one agent's observation to another's.
        self.obs_normalization = obs_normalization
        self.normalizers = nn.ModuleList(
            EmpiricalNormalization(d) if obs_normalization else nn.Identity() for d in self.obs_dims
        )
        dist_class, dist_cfg = resolve_class(distribution_cfg or {"class_name": "GaussianDistribution"})
        if not issubclass(dist_class, GaussianDistribution) or issubclass(dist_class, HeteroscedasticGaussianDistribution):
            # The per-agent ratio factorises the log-probability over action dimensions (`per_agent_log_prob`).
            raise ValueError(f"per-agent actors need rsl_rl's GaussianDistribution, got {dist_class.__name__}")
        self.distribution: GaussianDistribution = dist_class(output_dim, **dist_cfg)

    def normalised(self, obs: TensorDict) -> list[torch.Tensor]:
        return [norm(obs[agent]) for agent, norm in zip(self.agents, self.normalizers)]

    def sample_or_mean(self, mean: torch.Tensor, stochastic_output: bool) -> torch.Tensor:
        if stochastic_output:
            self.distribution.update(mean)
            return self.distribution.sample()
        return self.distribution.deterministic_output(mean)

    @property
    def output_mean(self) -> torch.Tensor:
        return self.distribution.mean

    @property
    def output_std(self) -> torch.Tensor:
        return self.distribution.std

    @property
    def output_entropy(self) -> torch.Tensor:
        return self.distribution.entropy

    @property
    def output_distribution_params(self) -> tuple[torch.Tensor, ...]:
        return self.distribution.params

    def get_output_log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
        return self.distribution.log_prob(outputs)

    def get_kl_divergence(self, old_params: tuple, new_params: tuple) -> torch.Tensor:
        return self.distribution.kl_divergence(old_params, new_params)

    def update_normalization(self, obs: TensorDict, learning: torch.Tensor | None = None) -> None:
        """Update the agents' observation normalisers; those of agents with `learning[i] == False` stay as they are."""
        if self.obs_normalization:
            for i, (agent, norm) in enumerate(zip(self.agents, self.normalizers)):
                if learning is None or bool(learning[i]):
                    norm.update(obs[agent])

    # -- what belongs to one agent (the schedule freezes it) ------------------------------------------

    def agent_parameters(self, agent: int) -> list[nn.Parameter]:
        """Parameters that belong to agent `agent` alone (its own network)."""
        raise NotImplementedError

    def agent_parameter_entries(self, agent: int) -> list[tuple[nn.Parameter, torch.Tensor]]:
        """Entries of shared parameters that belong to agent `agent`: (parameter, boolean mask) pairs.

        Here: the agent's entries of the action std. Subclasses add theirs (e.g. edges into its network).
        """
        std = self.distribution.std_param if self.distribution.std_type == "scalar" else self.distribution.log_std_param
        return [(std, torch.arange(std.shape[0], device=std.device) == agent)]

    def agent_buffers(self, agent: int) -> list[torch.Tensor]:
        """Buffers that belong to agent `agent` (its observation normaliser's statistics)."""
        return list(self.normalizers[agent].buffers())
