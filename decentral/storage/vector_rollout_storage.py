"""rsl_rl's `RolloutStorage` with one reward, value, return, advantage and log-probability per agent.

rsl_rl stores a scalar reward per environment (shape `(T, E, 1)`); the shared-critic PPO needs
`(T, E, A)` for A agents so that each agent gets its own return and advantage (rsl_rl issue #223 asks
for the same). Only the buffer shapes change: rsl_rl's mini-batch generators slice along time and
environment, so they carry the agent dimension through untouched.

Truncated backpropagation through time (`chunk_length`): the recurrent mini-batch generator can cut every
environment's rollout into chunks of `chunk_length` steps and treat each chunk as an environment of its own,
starting from the hidden state stored at its first step during the rollout. A mini-batch then holds many
short sequences instead of a few long ones (the update's sequential ticks are latency-bound), while the
samples of each mini-batch stay the same (chunks are ordered environment-major). With `chunk_length`
covering the whole rollout it is rsl_rl's generator, unchanged.
"""

from __future__ import annotations

from collections.abc import Generator

import torch
from rsl_rl.storage import RolloutStorage
from rsl_rl.utils import split_and_pad_trajectories
from tensordict import TensorDict


class ChunkBatch(RolloutStorage.Batch):
    """A chunked recurrent mini-batch that also carries its observations unpadded, step by step.

    `step_observations` (L, sequences) is what `unpad_trajectories(observations, masks)` returns, taken
    straight from the storage: a feed-forward critic reads it without unpadding the whole TensorDict.
    """

    step_observations: TensorDict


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
        chunk_length: int | None = None,
    ) -> None:
        super().__init__("rl", num_envs, num_transitions_per_env, obs, actions_shape, device)
        if chunk_length is not None and (chunk_length < 1 or num_transitions_per_env % chunk_length):
            raise ValueError(f"chunk_length {chunk_length} must divide the rollout length {num_transitions_per_env}")
        self.chunk_length = chunk_length if chunk_length and chunk_length < num_transitions_per_env else None
        """Steps per truncated-BPTT chunk, or None for whole trajectories."""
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

    def _save_hidden_states(self, hidden_states) -> None:
        """rsl_rl's, with a short path for the decentral actor's one state tensor and a feed-forward critic."""
        actor_state, critic_state = hidden_states
        if critic_state is None and isinstance(actor_state, torch.Tensor):
            if self.saved_hidden_state_a is None:
                self.saved_hidden_state_a = [actor_state.new_zeros(self.num_transitions_per_env, *actor_state.shape)]
            self.saved_hidden_state_a[0][self.step].copy_(actor_state)
            return
        super()._save_hidden_states(hidden_states)

    # -- truncated backpropagation through time -------------------------------------------------------

    def recurrent_mini_batch_generator(self, num_mini_batches: int, num_epochs: int = 8
                                       ) -> Generator[RolloutStorage.Batch, None, None]:
        if self.chunk_length is None:
            yield from super().recurrent_mini_batch_generator(num_mini_batches, num_epochs)
        else:
            yield from self.chunked_mini_batch_generator(self.chunk_length, num_mini_batches, num_epochs)

    def chunked_mini_batch_generator(self, chunk_length: int, num_mini_batches: int, num_epochs: int = 8
                                     ) -> Generator[RolloutStorage.Batch, None, None]:
        """Recurrent mini-batches of `chunk_length`-step chunks (with the whole rollout: rsl_rl's batches)."""
        T, L = self.num_transitions_per_env, chunk_length
        if L < 1 or T % L:
            raise ValueError(f"chunk_length {L} must divide the rollout length {T}")
        columns = self.num_envs * (T // L)
        if not 1 <= num_mini_batches <= columns:
            raise ValueError(f"num_mini_batches must be between 1 and the number of chunks ({columns})")

        def as_chunks(x: torch.Tensor) -> torch.Tensor:
            """(T, E, ...) -> (L, E * T/L, ...): chunk c of env e becomes column e * (T/L) + c."""
            chunks = x.reshape(T // L, L, x.shape[1], *x.shape[2:]).transpose(0, 1).transpose(1, 2)
            return chunks.reshape(L, columns, *x.shape[2:])

        observations = self.observations.apply(as_chunks, batch_size=[L, columns])
        dones = as_chunks(self.dones)
        # The end of every chunk cuts the sequence; the first step of a chunk starts one.
        padded_obs, masks = split_and_pad_trajectories(observations, dones)
        starts = torch.zeros_like(dones.squeeze(-1), dtype=torch.bool)
        starts[1:] = dones.squeeze(-1)[:-1].bool()
        starts[0] = True
        starts = starts.transpose(0, 1)  # (columns, L)
        # Hidden states stored during the rollout: (T, layers, E, H) -> (columns, L, layers, H).
        hidden_a = [as_chunks(h.transpose(1, 2)).transpose(0, 1) for h in self.saved_hidden_state_a or []]
        hidden_c = [as_chunks(h.transpose(1, 2)).transpose(0, 1) for h in self.saved_hidden_state_c or []]
        fields = {name: as_chunks(getattr(self, name))
                  for name in ("actions", "values", "advantages", "returns", "actions_log_prob")}
        dist_params = tuple(as_chunks(p) for p in self.distribution_params)

        def start_states(saved: list[torch.Tensor], lo: int, hi: int):
            """The stored state at each sequence start of columns lo:hi, as (layers, sequences, H)."""
            if not saved:
                return None
            states = [h[lo:hi][starts[lo:hi]].transpose(1, 0).contiguous() for h in saved]
            return states[0] if len(states) == 1 else tuple(states)

        # The mini-batches are the same in every epoch: slice them once (TensorDict slicing is not free).
        batches, first_traj = [], 0
        for i in range(num_mini_batches):
            lo, hi = i * columns // num_mini_batches, (i + 1) * columns // num_mini_batches
            last_traj = first_traj + int(starts[lo:hi].sum())
            batch = ChunkBatch(
                observations=padded_obs[:, first_traj:last_traj],
                actions=fields["actions"][:, lo:hi],
                values=fields["values"][:, lo:hi],
                advantages=fields["advantages"][:, lo:hi],
                returns=fields["returns"][:, lo:hi],
                old_actions_log_prob=fields["actions_log_prob"][:, lo:hi],
                old_distribution_params=tuple(p[:, lo:hi] for p in dist_params),
                hidden_states=(start_states(hidden_a, lo, hi), start_states(hidden_c, lo, hi)),
                masks=masks[:, first_traj:last_traj],
            )
            batch.step_observations = observations[:, lo:hi]
            batches.append(batch)
            first_traj = last_traj
        for _ in range(num_epochs):
            yield from batches
