"""rsl_rl's `RolloutStorage` with one reward, value, return, advantage and log-probability per agent.

rsl_rl stores a scalar reward per environment (shape `(T, E, 1)`); the shared-critic PPO needs
`(T, E, A)` for A agents so that each agent gets its own return and advantage (rsl_rl issue #223 asks
for the same). Only the buffer shapes change: rsl_rl's mini-batch generators slice along time and
environment, so they carry the agent dimension through untouched.
"""

from __future__ import annotations

import torch
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict


class VectorRolloutStorage(RolloutStorage):
    """Rollout storage whose rewards, values, returns, advantages and log-probs have one column per agent."""

    def __init__(
        self,
        num_envs: int,
        num_transitions_per_env: int,
        obs: TensorDict,
        actions_shape: tuple[int, ...] | list[int],
        num_agents: int,
        device: str = "cpu",
    ) -> None:
        super().__init__("rl", num_envs, num_transitions_per_env, obs, actions_shape, device)
        self.num_agents = num_agents
        shape = (num_transitions_per_env, num_envs, num_agents)
        self.rewards = torch.zeros(shape, device=self.device)
        self.values = torch.zeros(shape, device=self.device)
        self.actions_log_prob = torch.zeros(shape, device=self.device)
        self.returns = torch.zeros(shape, device=self.device)
        self.advantages = torch.zeros(shape, device=self.device)

    def add_transition(self, transition: RolloutStorage.Transition) -> None:
        """Same as rsl_rl's, but rewards and log-probs keep their agent column."""
        if self.step >= self.num_transitions_per_env:
            raise OverflowError("Rollout buffer overflow! Call clear() before adding new transitions.")
        self.observations[self.step].copy_(transition.observations)
        self.actions[self.step].copy_(transition.actions)
        self.rewards[self.step].copy_(transition.rewards.view(-1, self.num_agents))
        self.dones[self.step].copy_(transition.dones.view(-1, 1))
        self.values[self.step].copy_(transition.values)
        self.actions_log_prob[self.step].copy_(transition.actions_log_prob.view(-1, self.num_agents))
        if self.distribution_params is None:
            self.distribution_params = tuple(
                torch.zeros(self.num_transitions_per_env, *p.shape, device=self.device)
                for p in transition.distribution_params
            )
        for buffer, param in zip(self.distribution_params, transition.distribution_params):
            buffer[self.step].copy_(param)
        self._save_hidden_states(transition.hidden_states)
        self.step += 1
