"""Per-joint reward schedules: which agents learn, and with which reward weights, at each iteration.

A schedule is a list of phases, each active from its `start_iteration` until the next one. A phase
names the agents that learn (`hip_0`, or the groups `hip`, `knee`, `all`) and may override reward
weights per agent or group; everything else takes the `reward` section's defaults. Later names in
`weights` win over earlier ones, and an agent's own name wins over its group.
"""

from __future__ import annotations

import bisect
import dataclasses

import numpy as np

from decentral.config import RewardConfig, ScheduleConfig
from envs.joint_walker import AGENTS, RewardWeights


def agents_in(name: str) -> list[str]:
    """Agents named by an agent name or a group (`hip`, `knee`, `all`)."""
    if name == "all":
        return list(AGENTS)
    if name in AGENTS:
        return [name]
    return [agent for agent in AGENTS if agent.split("_")[0] == name]


class RewardSchedule:
    def __init__(self, schedule: ScheduleConfig, rewards: RewardConfig) -> None:
        self.phases = schedule.phases
        self.defaults = dataclasses.asdict(rewards)
        self.starts = [phase.start_iteration for phase in self.phases]

    def phase_index(self, iteration: int) -> int:
        return bisect.bisect_right(self.starts, iteration) - 1

    def learning(self, phase: int) -> np.ndarray:
        """Boolean mask over `AGENTS`: True for the agents that learn in `phase`."""
        names = {agent for name in self.phases[phase].learn for agent in agents_in(name)}
        return np.array([agent in names for agent in AGENTS])

    def reward_weights(self, phase: int) -> dict[str, RewardWeights]:
        overrides = self.phases[phase].weights
        out = {}
        for agent in AGENTS:
            weights = dict(self.defaults)
            # Groups first, then the agent's own entry, so the most specific setting wins.
            for name in sorted(overrides, key=lambda n: n == agent):
                if agent in agents_in(name):
                    weights.update(overrides[name])
            out[agent] = RewardWeights(**weights)
        return out

    def describe(self, phase: int) -> str:
        learners = [a for a, on in zip(AGENTS, self.learning(phase)) if on]
        return f"phase {phase} (from iteration {self.starts[phase]}): learning {', '.join(learners) or 'nobody'}"
