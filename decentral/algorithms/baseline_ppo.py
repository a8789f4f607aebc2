"""rsl_rl's PPO for the single-agent MLP baseline, with time-outs bootstrapped like `VectorPPO`'s.

The only change is the bootstrap of truncated episodes (`bootstrap_time_outs`), so the baseline and the
decentral controller differ in the controller alone.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from tensordict import TensorDict

from decentral.algorithms.time_outs import bootstrap_time_outs


class BaselinePPO(PPO):
    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict) -> None:
        rewards, extras = bootstrap_time_outs(self.critic, self.gamma, rewards.to(self.device), extras)
        super().process_env_step(obs, rewards, dones, extras)
