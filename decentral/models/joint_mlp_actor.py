"""Ablation actor `mlp_per_joint`: one MLP per joint agent, no connectome, no coordination.

Each agent's MLP reads only its own observation group (same decentralisation as the BrainRNN
controller) and is sized to about the same number of trainable parameters as that joint's BrainRNN.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.modules import MLP
from rsl_rl.utils import unpad_trajectories
from tensordict import TensorDict

from decentral.controller.spec import ControllerSpec, controller_spec_from_dict
from decentral.models.per_agent_actor import PerAgentActor


class JointMLPActor(PerAgentActor):
    is_recurrent: bool = False

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str, output_dim: int,
                 controller: ControllerSpec | dict | None = None, obs_normalization: bool = True,
                 distribution_cfg: dict | None = None) -> None:
        if controller is None:
            raise ValueError("JointMLPActor needs a `controller` spec (see decentral.controller.mlp_per_joint)")
        controller = controller_spec_from_dict(controller)
        super().__init__(obs, list(controller.agents), output_dim, obs_normalization, distribution_cfg)
        self.obs_groups = list(obs_groups[obs_set])
        self.mlps = nn.ModuleList(
            MLP(d, 1, list(controller.hidden_dims[a]), controller.activation)
            for a, d in zip(self.agents, self.obs_dims)
        )

    def forward(self, obs: TensorDict, masks=None, hidden_state=None, stochastic_output: bool = False):
        obs = unpad_trajectories(obs, masks) if masks is not None else obs
        mean = torch.cat([mlp(x) for mlp, x in zip(self.mlps, self.normalised(obs))], -1)
        return self.sample_or_mean(mean, stochastic_output)

    def agent_parameters(self, agent: int) -> list[nn.Parameter]:
        return list(self.mlps[agent].parameters())

    def reset(self, dones=None, hidden_state=None) -> None:
        pass

    def get_hidden_state(self):
        return None

    def detach_hidden_state(self, dones=None) -> None:
        pass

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
