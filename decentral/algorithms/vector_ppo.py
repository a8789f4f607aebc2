"""Shared-critic PPO with one reward, return, advantage and ratio per agent (a subclass of rsl_rl's PPO).

rsl_rl's PPO treats the policy as one agent with one scalar reward. Here the actor is the decentral
controller (one action dimension per joint agent) and the critic is centralised: it sees the global
state and outputs one value per agent. What changes relative to rsl_rl:

- rewards, values, returns and advantages carry an agent column (`VectorRolloutStorage`); GAE runs per
  agent (rsl_rl's recursion broadcasts over that column unchanged), advantages are normalised per agent;
- each agent's probability ratio comes from its own action dimensions only, and the loss is the sum of
  the per-agent clipped surrogate losses (plus the value loss of every agent's return);
- agents that do not learn yet (reward schedule) contribute no surrogate term, and everything that belongs
  to them (network, delayed edges into it, action std, observation normaliser) stays unchanged (`FrozenAgents`),
  and once they learn, their entries of shared tensors step like a fresh Adam's (`AgentEntrySteps`);
- truncated episodes are bootstrapped from the critic's value of the state they ended in (`bootstrap_time_outs`);
- with `return_normalization` each agent's rewards are divided by a running std of its discounted return
  before they are stored (`decentral.algorithms.return_normalization`);
- with `teacher_weight > 0` (`ppo.teacher_coef`, set by the runner each iteration as it decays) each mini-batch's
  loss adds that weight times the cloning term toward the teacher's labels the rollout carries
  (`decentral.cloning.teacher_term`).

With one agent and all rewards equal this reduces exactly to rsl_rl's PPO update (tested).
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Protocol

import torch
import torch.nn as nn
from rsl_rl.algorithms import PPO
from rsl_rl.utils import resolve_class, resolve_obs_groups, unpad_trajectories
from tensordict import TensorDict

from decentral.algorithms.entry_steps import AgentEntrySteps
from decentral.algorithms.frozen import FrozenAgents
from decentral.algorithms.return_normalization import ReturnNormalization
from decentral.algorithms.time_outs import bootstrap_time_outs
from decentral.cloning.teacher_term import TEACHER_GROUP, teacher_loss
from decentral.models.per_agent_actor import PerAgentActor
from decentral.storage import ChunkBatch, VectorRolloutStorage


class MultiAgentVecEnv(Protocol):
    """What `VectorPPO` needs of an rsl_rl `VecEnv` beyond rsl_rl's own interface."""

    num_envs: int
    num_actions: int
    num_agents: int
    """Agents, i.e. reward, value and return columns."""
    agent_of_action: list[int]
    """The agent each action dimension belongs to."""


class VectorPPO(ReturnNormalization, PPO):
    """PPO for A agents with a centralised critic (MAPPO-style), built on rsl_rl's PPO and storage."""

    def __init__(self, actor, critic, storage: VectorRolloutStorage, agent_of_action: list[int],
                 return_normalization: bool = False, return_clip: float = 10.0, **kwargs) -> None:
        if kwargs.get("rnd_cfg") or kwargs.get("symmetry_cfg"):
            raise ValueError("VectorPPO supports neither RND nor symmetry augmentation")
        super().__init__(actor, critic, storage, **kwargs)
        self.agent_of_action = torch.as_tensor(agent_of_action, dtype=torch.long, device=self.device)
        self.num_agents = int(self.agent_of_action.max()) + 1
        self.init_return_normalization(return_normalization, self.num_agents, return_clip)
        self._one_action_per_agent = torch.equal(self.agent_of_action, torch.arange(self.num_agents, device=self.device))
        self.learning = torch.ones(self.num_agents, dtype=torch.bool, device=self.device)
        """Which agents learn in the current schedule phase."""
        self.teacher_weight = 0.0
        """The cloning term's weight in the next update (0: none; the rollout must then carry teacher labels)."""
        # One multi-tensor step instead of a Python loop over ~60 parameters (torch picks the loop on CPU);
        # the same update rule, measured ~4x cheaper per step here.
        for group in self.optimizer.param_groups:
            group["foreach"] = True

    # -- per-agent log-probabilities ------------------------------------------------------------------

    def per_agent_log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        """Log-probability of `actions` under the actor's current Gaussian, summed per agent: (..., A)."""
        # Normal(mean, std).log_prob written out (the same expression), without building a distribution per call.
        mean, std = self.actor.output_mean, self.actor.output_std
        per_dim = -((actions - mean) ** 2) / (2 * std**2) - std.log() - math.log(math.sqrt(2 * math.pi))
        if self._one_action_per_agent:  # action i is agent i's: the sum below would be a copy
            return per_dim
        out = per_dim.new_zeros(*per_dim.shape[:-1], self.num_agents)
        return out.index_add_(-1, self.agent_of_action, per_dim)

    def act(self, obs: TensorDict) -> torch.Tensor:
        # Draw the initial hidden state before rsl_rl records it, so storage holds the state the rollout used.
        if self.actor.is_recurrent and self.actor.get_hidden_state() is None:
            self.actor.init_hidden_state(obs.batch_size[0])
        # rsl_rl's `act`, with the per-agent log-probability in place of the joint one (computed once, not twice).
        self.transition.hidden_states = (self.actor.get_hidden_state(), self.critic.get_hidden_state())
        actions = self.actor(obs, stochastic_output=True).detach()
        self.transition.actions = actions
        self.transition.values = self.critic(obs).detach()
        self.transition.actions_log_prob = self.per_agent_log_prob(actions).detach()
        self.transition.distribution_params = tuple(p.detach() for p in self.actor.output_distribution_params)
        self.transition.observations = obs
        return actions

    def process_env_step(self, obs: TensorDict, rewards: torch.Tensor, dones: torch.Tensor, extras: dict) -> None:
        # Bootstrap time-outs per agent from V(final state) (the parent's version uses V(s_t), one column).
        rewards = rewards.reshape(-1, self.num_agents).to(self.device)
        rewards = self.normalise_rewards(rewards, dones)  # before the bootstrap: the values are in scaled units
        rewards, extras = bootstrap_time_outs(self.critic, self.gamma, rewards, extras)
        super().process_env_step(obs, rewards, dones, extras)

    def compute_returns(self, obs: TensorDict) -> None:
        super().compute_returns(obs)  # GAE; rsl_rl's recursion broadcasts over the agent column
        advantages = self.storage.returns - self.storage.values
        if not self.normalize_advantage_per_mini_batch:
            advantages = _normalise_per_agent(advantages)
        self.storage.advantages = advantages

    # -- the update ----------------------------------------------------------------------------------

    def update(self) -> dict[str, float]:
        if self.actor.is_recurrent or self.critic.is_recurrent:
            batches = self.storage.recurrent_mini_batch_generator(self.num_mini_batches, self.num_learning_epochs)
        else:
            batches = self.storage.mini_batch_generator(self.num_mini_batches, self.num_learning_epochs)
        learning = self.learning.to(torch.float32)
        frozen = FrozenAgents(self.actor, self.learning)
        # Shared entries of an agent that was frozen step like a fresh Adam's once it learns (`AgentEntrySteps`).
        entry_steps = (AgentEntrySteps(self.optimizer, self.actor, self.learning)
                       if isinstance(self.actor, PerAgentActor) else None)
        totals: dict[str, float] = defaultdict(float)
        num_updates = 0

        for batch in batches:
            advantages = batch.advantages
            if self.normalize_advantage_per_mini_batch:
                advantages = _normalise_per_agent(advantages)

            # Re-evaluate the stored actions under the current parameters.
            self.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0],
                       stochastic_output=True)
            log_prob = self.per_agent_log_prob(batch.actions)
            if isinstance(batch, ChunkBatch) and not self.critic.is_recurrent:
                values = self.critic(batch.step_observations)  # = unpadding batch.observations, without the copy
            else:
                values = self.critic(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[1])
            entropy = self.actor.output_entropy

            if self.desired_kl is not None and self.schedule == "adaptive":
                self._adapt_learning_rate(batch.old_distribution_params, self.actor.output_distribution_params)

            # One clipped surrogate per agent, from that agent's own ratio; summed over learning agents.
            ratio = torch.exp(log_prob - batch.old_actions_log_prob)
            surrogate = torch.max(
                -advantages * ratio,
                -advantages * torch.clamp(ratio, 1.0 - self.clip_param, 1.0 + self.clip_param),
            )
            surrogate_per_agent = surrogate.reshape(-1, self.num_agents).mean(0)
            surrogate_loss = (surrogate_per_agent * learning).sum()

            # The critic regresses every agent's return (frozen agents included: their values still matter).
            if self.use_clipped_value_loss:
                value_clipped = batch.values + (values - batch.values).clamp(-self.clip_param, self.clip_param)
                value_losses = torch.max((values - batch.returns).pow(2), (value_clipped - batch.returns).pow(2))
            else:
                value_losses = (batch.returns - values).pow(2)
            value_loss = value_losses.reshape(-1, self.num_agents).mean(0).sum()

            loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy.mean()
            if TEACHER_GROUP in batch.observations.keys():  # logged on, also once its weight has decayed to 0
                with torch.set_grad_enabled(self.teacher_weight > 0.0):
                    cloning = teacher_loss(self.actor.output_mean, _step_aligned(batch, TEACHER_GROUP))
                if self.teacher_weight > 0.0:
                    loss = loss + self.teacher_weight * cloning
                totals["teacher"] += cloning.item()
            elif self.teacher_weight > 0.0:
                raise RuntimeError("teacher_weight > 0 but the rollout carries no teacher labels "
                                   "(JointWalkerRslEnv(teacher=True))")

            self.optimizer.zero_grad()
            loss.backward()
            frozen.drop_gradients()
            nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
            if entry_steps is not None:
                entry_steps.before_step()
            self.optimizer.step()
            if entry_steps is not None:
                entry_steps.after_step()
            frozen.restore_entries()

            num_updates += 1
            totals["value"] += value_loss.item()
            totals["surrogate"] += surrogate_loss.item()
            totals["entropy"] += entropy.mean().item()
            for agent, value in enumerate(surrogate_per_agent.tolist()):
                totals[f"surrogate_agent_{agent}"] += value

        obs = self.storage.observations.flatten(0, 1)
        if isinstance(self.actor, PerAgentActor):
            self.actor.update_normalization(obs, learning=self.learning)
        else:  # a plain rsl_rl actor has one normaliser; FrozenAgents refuses to freeze agents of such an actor
            self.actor.update_normalization(obs)
        self.critic.update_normalization(obs)
        self.storage.clear()
        return {key: value / max(num_updates, 1) for key, value in totals.items()}

    def _adapt_learning_rate(self, old_params: tuple, new_params: tuple) -> None:
        """rsl_rl's adaptive schedule: shrink the step when the KL overshoots, grow it when it undershoots."""
        with torch.inference_mode():
            kl_mean = self.actor.get_kl_divergence(old_params, new_params).mean()
            if kl_mean > self.desired_kl * 2.0:
                self.learning_rate = max(1e-5, self.learning_rate / 1.5)
            elif 0.0 < kl_mean < self.desired_kl / 2.0:
                self.learning_rate = min(1e-2, self.learning_rate * 1.5)
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate

    # -- construction from an rsl_rl-style config ---------------------------------------------------

    @staticmethod
    def construct_algorithm(obs: TensorDict, env: MultiAgentVecEnv, cfg: dict, device: str) -> "VectorPPO":
        """Like `PPO.construct_algorithm`, but with one critic output and one reward column per agent."""
        alg_class, alg_cfg = resolve_class(cfg["algorithm"])
        actor_class, actor_cfg = resolve_class(cfg["actor"])
        critic_class, critic_cfg = resolve_class(cfg["critic"])
        cfg["obs_groups"] = resolve_obs_groups(obs, cfg["obs_groups"], ["actor", "critic"])
        num_agents = env.num_agents
        actor = actor_class(obs, cfg["obs_groups"], "actor", env.num_actions, **actor_cfg).to(device)
        critic = critic_class(obs, cfg["obs_groups"], "critic", num_agents, **critic_cfg).to(device)
        storage = VectorRolloutStorage(env.num_envs, cfg["num_steps_per_env"], obs, [env.num_actions], num_agents,
                                       device, chunk_length=cfg.get("bptt_chunk_length") or None)
        return alg_class(actor, critic, storage, agent_of_action=env.agent_of_action,
                         device=device, **alg_cfg, multi_gpu_cfg=cfg.get("multi_gpu"))


def _step_aligned(batch, group: str) -> torch.Tensor:
    """Observation group `group` of a mini-batch, laid out like its actions (and the actor's outputs): a chunked
    batch's step observations, a recurrent batch's padded trajectories unpadded, a flat batch as it is."""
    if isinstance(batch, ChunkBatch):
        return batch.step_observations[group]
    if batch.masks is not None:
        return unpad_trajectories(batch.observations[group], batch.masks)
    return batch.observations[group]


def _normalise_per_agent(advantages: torch.Tensor) -> torch.Tensor:
    flat = advantages.reshape(-1, advantages.shape[-1])
    return (advantages - flat.mean(0)) / (flat.std(0) + 1e-8)
