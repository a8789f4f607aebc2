"""DAgger's data: the states the walker visits, each labelled with the teacher's action, cut into episodes.

A rollout runs `num_envs` real walkers (`JointWalkerVecEnv`, real Box2D) for `steps` steps from fresh episodes.
At every step each environment's teacher (`HeuristicTeacher`) labels the state (the clean gym observation,
without `env.body.obs_noise`: the state the PPO teacher term labels too), and the walker executes, per
environment and step, the teacher's action with probability `beta` and else the student's deterministic action
(DAgger's mixture policy; beta = 1 is plain behaviour cloning on the teacher's own states). The student runs its
recurrent state along, reset at every episode start, as in training and evaluation.

Each agent's observation is kept apart (`obs[agent]`): the per-joint networks see only their own, so the fit
regresses agent i's action on agent i's observation history, plus what reaches it through the coordination
network. An episode cut by the end of the rollout is kept as far as it went: its states were visited.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from tensordict import TensorDict

from decentral.cloning.teacher import HeuristicTeacher
from envs.joint_walker import AGENTS


@dataclass
class Episode:
    """One episode (or the part of it a rollout covered): per-agent observations (T, d_agent), labels (T, 4)."""

    obs: dict[str, np.ndarray]
    labels: np.ndarray
    fell: bool = False
    env: int = 0
    """The rollout's environment it ran in."""
    first: bool = True
    """Whether it is the environment's first episode of the rollout (started from the rollout's seeded reset)."""

    def __len__(self) -> int:
        return int(self.labels.shape[0])


@dataclass
class RolloutStats:
    steps: int = 0
    teacher_steps: int = 0
    """Steps on which the teacher's action was executed (DAgger's teacher steps, reported apart from PPO's)."""
    episodes_finished: int = 0
    falls: int = 0
    returns: list[float] = field(default_factory=list)
    """Native returns of the episodes that finished inside the rollout (mixture policy)."""


@dataclass
class Dataset:
    """The aggregate of every rollout's episodes."""

    episodes: list[Episode] = field(default_factory=list)

    def add(self, episodes: list[Episode]) -> None:
        self.episodes.extend(e for e in episodes if len(e))

    @property
    def steps(self) -> int:
        return sum(len(e) for e in self.episodes)


@torch.no_grad()
def collect(actor, env, beta: float, steps: int, seed: int, rng: np.random.Generator) -> tuple[list[Episode], RolloutStats]:
    """Roll out the beta-mixture for `steps` steps in every environment of `env`, from fresh episodes seeded
    `seed + j`; returns the labelled episodes and what happened. `actor` is a `DecentralActor` (its `tick`)."""
    n = env.num_envs
    obs, _ = env.reset(seed=seed)
    teacher = HeuristicTeacher(n)
    hidden = actor.union.initial_state(n)
    rows: list[list[tuple[dict, np.ndarray]]] = [[] for _ in range(n)]
    first = np.ones(n, dtype=bool)
    episodes: list[Episode] = []
    stats = RolloutStats()
    for _ in range(steps):
        # The clean state (no `env.body.obs_noise`), as the PPO teacher term labels it (`JointWalkerRslEnv`): the
        # scripted walker's label is the action for where the walker is, not for what its noisy sensors read.
        labels = teacher.label(env.gym_observation)
        td = TensorDict({a: torch.as_tensor(obs[a], dtype=torch.float32) for a in AGENTS}, batch_size=[n])
        mean, hidden = actor.tick(td, hidden)
        student = np.clip(mean.numpy(), -1.0, 1.0)
        use_teacher = rng.random(n) < beta
        actions = np.where(use_teacher[:, None], labels, student)
        for j in range(n):
            rows[j].append(({a: obs[a][j] for a in AGENTS}, labels[j]))
        obs, _, _, terminated, truncated, infos = env.step(actions)
        stats.steps += n
        stats.teacher_steps += int(use_teacher.sum())
        done = terminated | truncated
        if done.any():
            for j in np.flatnonzero(done):
                fell = bool(infos["fell"][j])
                episodes.append(_episode(rows[j], fell, j, bool(first[j])))
                rows[j] = []
                first[j] = False
                stats.episodes_finished += 1
                stats.falls += fell
                stats.returns.append(float(infos["episode_return"][j]))
            teacher.reset(done)
            hidden = actor.union.reset_state(hidden, torch.as_tensor(done))
    episodes.extend(_episode(r, False, j, bool(first[j])) for j, r in enumerate(rows) if r)
    return episodes, stats


def _episode(rows: list[tuple[dict, np.ndarray]], fell: bool, env: int, first: bool) -> Episode:
    return Episode(obs={a: np.stack([o[a] for o, _ in rows]).astype(np.float32) for a in AGENTS},
                   labels=np.stack([label for _, label in rows]).astype(np.float32), fell=fell, env=env, first=first)


def padded(episodes: list[Episode]) -> tuple[dict[str, torch.Tensor], torch.Tensor, torch.Tensor]:
    """Episodes side by side, time first: obs[agent] (T, B, d), labels (T, B, 4), mask (T, B) of real steps."""
    length = max(len(e) for e in episodes)
    batch = len(episodes)
    obs = {}
    for a in AGENTS:
        block = np.zeros((length, batch, episodes[0].obs[a].shape[1]), dtype=np.float32)
        for b, e in enumerate(episodes):
            block[: len(e), b] = e.obs[a]
        obs[a] = torch.from_numpy(block)
    labels = np.zeros((length, batch, len(AGENTS)), dtype=np.float32)
    mask = np.zeros((length, batch), dtype=bool)
    for b, e in enumerate(episodes):
        labels[: len(e), b] = e.labels
        mask[: len(e), b] = True
    return obs, torch.from_numpy(labels), torch.from_numpy(mask)
