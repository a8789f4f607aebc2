"""The per-joint walker's training path (`envs.joint_walker.JointWalkerVecEnv`) as an rsl_rl `VecEnv`.

Observations are a TensorDict with one group per agent (`hip_0`, ...) for the decentral actor and a
`state` group (the full observation) for the centralised critic. Two modes:

- `multi_agent=True`: rewards are `(num_envs, num_agents)`, one column per joint agent, for `VectorPPO`;
  the actions of agents that do not learn yet are replaced by their fixed action (the reference gait's
  action at the current phase, or zero) before they reach the physics.
- `multi_agent=False`: the single-agent walker for rsl_rl's own PPO and MLP (the baseline): the actor
  reads `state`, the reward is BipedalWalker's native one.

With `teacher=True` (`ppo.teacher_coef > 0`) the observations also carry a `teacher` group: gymnasium's scripted
walker's action for each environment's current state, its state machine stepped on every state the environment
visits and restarted with each episode (`decentral.cloning.teacher_term`); no model reads it, the update does.

`fall_reward` (`ppo.train_fall_reward`): the native reward of a fall as training sees it. BipedalWalker gives
exactly -100 on the step the hull touches the ground (or the walker leaves the map); here that step's native
reward becomes `fall_reward`, in each agent's reward times its native weight. The episode returns this adapter
logs stay native: only what PPO learns from changes.
"""

from __future__ import annotations

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from decentral.cloning.teacher_term import TEACHER_GROUP
from decentral.frozen_actions import hold_frozen_actions
from envs.joint_walker import AGENTS, JointWalkerVecEnv, RewardWeights

#: BipedalWalker's reward on the step it falls (`envs.joint_walker.walker`).
NATIVE_FALL_REWARD = -100.0


class JointWalkerRslEnv(VecEnv):
    """rsl_rl view of `JointWalkerVecEnv`."""

    def __init__(self, vec_env: JointWalkerVecEnv, multi_agent: bool = True, frozen_action: str = "reference",
                 device: str = "cpu", teacher: bool = False, fall_reward: float = NATIVE_FALL_REWARD) -> None:
        self.vec = vec_env
        self.fall_reward = float(fall_reward)
        self.teacher = None
        if teacher:
            from decentral.cloning.teacher import HeuristicTeacher

            self.teacher = HeuristicTeacher(vec_env.num_envs)
        self.multi_agent = multi_agent
        self.frozen_action = frozen_action
        self.agents = list(AGENTS)
        self.num_envs = vec_env.num_envs
        self.num_actions = len(self.agents)
        self.num_agents = len(self.agents) if multi_agent else 1
        self.agent_of_action = list(range(self.num_agents)) if multi_agent else [0] * self.num_actions
        self.max_episode_length = vec_env.max_cycles
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long)
        self.device = device
        self.cfg = {"num_envs": self.num_envs, "multi_agent": multi_agent}
        self.learning = np.ones(len(self.agents), dtype=bool)
        self.episode_returns: list[float] = []
        """Native (BipedalWalker) returns of episodes finished since the last `pop_episode_stats`."""
        self.episode_lengths: list[int] = []
        self.episode_shaped_returns: list[np.ndarray] = []
        self._shaped = np.zeros((self.num_envs, len(self.agents)))
        self._native_sum, self._native_steps = 0.0, 0
        self._obs: TensorDict | None = None

    # -- schedule hooks --------------------------------------------------------------------------------

    def set_learning(self, learning: np.ndarray) -> None:
        """Agents with `learning[i] == False` hold their fixed action."""
        self.learning = np.asarray(learning, dtype=bool)

    def set_reward_weights(self, weights: dict[str, RewardWeights]) -> None:
        self.vec.set_reward_weights(weights)

    # -- VecEnv API ----------------------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> TensorDict:
        obs, state = self.vec.reset(seed=seed)
        if self.teacher is not None:
            self.teacher.reset()
        self.episode_length_buf.zero_()
        self._shaped[:] = 0.0
        self._obs = self._to_tensordict(obs, state)
        return self._obs

    def get_observations(self) -> TensorDict:
        if self._obs is None:
            return self.reset()
        return self._obs

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        act = actions.detach().cpu().numpy().astype(np.float32).reshape(self.num_envs, self.num_actions)
        if self.multi_agent:
            act = hold_frozen_actions(act, self.learning, self.frozen_action, self.vec.reference_actions)
        obs, state, rewards, terminated, truncated, infos = self.vec.step(np.clip(act, -1.0, 1.0))
        done = terminated | truncated
        self.episode_length_buf += 1
        self._shaped += rewards
        self._native_sum += float(np.sum(infos["reward_native"]))
        self._native_steps += self.num_envs
        for env in np.flatnonzero(done):
            self.episode_returns.append(float(infos["episode_return"][env]))
            self.episode_lengths.append(int(infos["episode_length"][env]))
            self.episode_shaped_returns.append(self._shaped[env].copy())
            self._shaped[env] = 0.0
        self.episode_length_buf[torch.as_tensor(done)] = 0
        if self.teacher is not None:
            self.teacher.reset(done)  # the finished envs' returned observation is their next episode's first
        self._obs = self._to_tensordict(obs, state)
        native = infos["reward_native"]
        if self.fall_reward != NATIVE_FALL_REWARD and infos["fell"].any():
            change = np.where(infos["fell"], self.fall_reward - NATIVE_FALL_REWARD, 0.0)
            native = native + change
            rewards = rewards + (change[:, None] * self.vec.native_weights[None, :]).astype(rewards.dtype)
        if self.multi_agent:
            reward = torch.as_tensor(rewards, dtype=torch.float32)
        else:
            reward = torch.as_tensor(native, dtype=torch.float32).reshape(-1)
        time_outs = truncated & ~terminated
        extras = {"time_outs": torch.as_tensor(time_outs, dtype=torch.float32)}
        if time_outs.any():  # the state each timed-out episode ended in, to bootstrap its value from
            final_state = torch.as_tensor(infos["final_state"], dtype=torch.float32)
            extras["final_state"] = TensorDict({"state": final_state}, batch_size=[self.num_envs], device=self.device)
        return self._obs, reward, torch.as_tensor(done, dtype=torch.long), extras

    def pop_episode_stats(self) -> dict[str, list]:
        stats = {"returns": self.episode_returns, "lengths": self.episode_lengths,
                 "shaped_returns": self.episode_shaped_returns,
                 "native_reward_per_step": self._native_sum / max(self._native_steps, 1)}
        self.episode_returns, self.episode_lengths, self.episode_shaped_returns = [], [], []
        self._native_sum, self._native_steps = 0.0, 0
        return stats

    def close(self) -> None:
        self.vec.close()

    def _to_tensordict(self, obs: dict[str, np.ndarray], state: np.ndarray) -> TensorDict:
        groups = {agent: torch.as_tensor(obs[agent], dtype=torch.float32) for agent in self.agents}
        groups["state"] = torch.as_tensor(state, dtype=torch.float32)
        if self.teacher is not None:  # one label per state, each state labelled once (the teacher steps)
            groups[TEACHER_GROUP] = torch.as_tensor(self.teacher.label(self.vec.gym_observation))
        return TensorDict(groups, batch_size=[self.num_envs], device=self.device)
