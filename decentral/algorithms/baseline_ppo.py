"""rsl_rl's PPO for the single-agent MLP baseline, with time-outs bootstrapped like `VectorPPO`'s.

The only changes are the bootstrap of truncated episodes (`bootstrap_time_outs`) and the optional return
normalisation (`ReturnNormalization`, one column), both as in `VectorPPO`, so the baseline and the decentral
controller differ in the controller alone.
"""

from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from tensordict import TensorDict

from decentral.algorithms.return_normalization import ReturnNormalization
from decentral.algorithms.time_outs import bootstrap_time_outs


class BaselinePPO(ReturnNormalization, PPO):
    def __init__(self, *args, return_normalization: bool = False, return_clip: float = 10.0, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.init_return_normalization(return_normalization, 1, return_clip)

    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict) -> None:
        # Scaled before the bootstrap: the critic's values are in the scaled units.
        rewards = self.normalise_rewards(rewards.to(self.device).reshape(-1, 1), dones).reshape(-1)
        rewards, extras = bootstrap_time_outs(self.critic, self.gamma, rewards, extras)
        super().process_env_step(obs, rewards, dones, extras)
