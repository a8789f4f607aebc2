"""Ablation actor `mlp_per_joint`: one MLP per joint agent, no connectome, no coordination.

Each agent's MLP reads only its own observation group (same decentralisation as the BrainRNN
controller) and is sized to about the same number of trainable parameters as that joint's BrainRNN.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.modules import MLP, EmpiricalNormalization
from rsl_rl.utils import resolve_class, unpad_trajectories
from tensordict import TensorDict


class JointMLPActor(nn.Module):
    is_recurrent: bool = False

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 controller: dict | None = None, obs_normalization: bool = True,
                 distribution_cfg: dict | None = None) -> None:
        super().__init__()
        assert controller is not None
        self.agents = list(controller["agents"])
        self.obs_groups = list(obs_groups[obs_set])
        self.obs_normalization = obs_normalization
        self.obs_dims = [obs[a].shape[-1] for a in self.agents]
        self.normalizers = nn.ModuleList(
            EmpiricalNormalization(obs[a].shape[-1]) if obs_normalization else nn.Identity() for a in self.agents
        )
        self.mlps = nn.ModuleList(
            MLP(obs[a].shape[-1], 1, list(controller["hidden_dims"][a]), controller.get("activation", "tanh"))
            for a in self.agents
        )
        dist_class, dist_cfg = resolve_class(distribution_cfg or {"class_name": "GaussianDistribution"})
        self.distribution = dist_class(output_dim, **dist_cfg)

    def forward(self, obs: TensorDict, masks=None, hidden_state=None, stochastic_output: bool = False):
        obs = unpad_trajectories(obs, masks) if masks is not None else obs
        mean = torch.cat([mlp(norm(obs[a])) for a, mlp, norm in zip(self.agents, self.mlps, self.normalizers)], -1)
        if stochastic_output:
            self.distribution.update(mean)
            return self.distribution.sample()
        return self.distribution.deterministic_output(mean)

    def agent_parameters(self, agent: int) -> list[nn.Parameter]:
        return list(self.mlps[agent].parameters())

    def reset(self, dones=None, hidden_state=None) -> None:
        pass

    def get_hidden_state(self):
        return None

    def detach_hidden_state(self, dones=None) -> None:
        pass

    @property
    def output_mean(self):
        return self.distribution.mean

    @property
    def output_std(self):
        return self.distribution.std

    @property
    def output_entropy(self):
        return self.distribution.entropy

    @property
    def output_distribution_params(self):
        return self.distribution.params

    def get_output_log_prob(self, outputs):
        return self.distribution.log_prob(outputs)

    def get_kl_divergence(self, old_params, new_params):
        return self.distribution.kl_divergence(old_params, new_params)

    def update_normalization(self, obs: TensorDict) -> None:
        if self.obs_normalization:
            for agent, norm in zip(self.agents, self.normalizers):
                norm.update(obs[agent])

    def as_jit(self) -> nn.Module:
        return _ExportedJointMLP(self)


class _ExportedJointMLP(nn.Module):
    def __init__(self, actor: JointMLPActor) -> None:
        super().__init__()
        self.actor = actor  # traced and saved right away, so no copy is needed
        self.obs_dims = list(self.actor.obs_dims)

    def forward(self, obs: torch.Tensor, hidden: torch.Tensor):
        parts = torch.split(obs, self.obs_dims, dim=-1)
        mean = torch.cat([mlp(norm(p)) for p, mlp, norm in zip(parts, self.actor.mlps, self.actor.normalizers)], -1)
        return mean, hidden

    def get_dummy_inputs(self):
        return torch.zeros(1, sum(self.obs_dims)), torch.zeros(1, 1)
