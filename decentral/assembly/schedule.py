"""Per-joint reward schedules: which agents learn, and with which reward weights, at each iteration.

A schedule is a list of phases, each active from its start until the next one. A phase starts at a
training iteration (`start_iteration`), at an env step (`start_step`) or at a fraction of the run's budget
(`start_fraction`, of `run.iterations * num_envs * num_steps_per_env` env steps): exactly one of the three.
Steps and fractions keep their meaning when `num_envs` or `num_steps_per_env` changes;
`decentral.schedule_phases.resolve_phase_starts` turns all three into iterations, the first iteration whose env-step count (the env steps collected before it
starts, `iteration * steps_per_iteration`) reaches the start. A phase names the agents that learn (`hip_0`,
or the groups `hip`, `knee`, `all`) and may override reward weights per agent or group; everything else
takes the `reward` section's defaults. Later names in `weights` win over earlier ones, and an agent's own
name wins over its group.
"""

from __future__ import annotations

import bisect
import dataclasses

import numpy as np

from decentral.config import Config, RewardConfig, ScheduleConfig
from decentral.schedule_phases import START_KEYS, resolve_phase_starts
from envs.joint_walker import AGENTS, RewardWeights


def agents_in(name: str) -> list[str]:
    """Agents named by an agent name or a group (`hip`, `knee`, `all`)."""
    if name == "all":
        return list(AGENTS)
    if name in AGENTS:
        return [name]
    return [agent for agent in AGENTS if agent.split("_")[0] == name]


def _number(value: int | float) -> str:
    return f"{value:,}" if isinstance(value, int) else repr(value)


class RewardSchedule:
    def __init__(self, schedule: ScheduleConfig, rewards: RewardConfig, steps_per_iteration: int, iterations: int,
                 source: str = "the config") -> None:
        self.phases = schedule.phases
        self.defaults = dataclasses.asdict(rewards)
        self.steps_per_iteration = steps_per_iteration
        self.starts = resolve_phase_starts(self.phases, steps_per_iteration, iterations, source)

    @classmethod
    def for_config(cls, config: Config, num_envs: int | None = None) -> RewardSchedule:
        """The schedule of `config`, resolved for `num_envs` environments (default `env.num_envs`)."""
        steps = (num_envs or config.env.num_envs) * config.ppo.num_steps_per_env
        return cls(config.schedule, config.reward, steps, config.run.iterations)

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
        """`phase 1 (from iteration 123 = env step 251,904, start_fraction 0.25): learning hip_0, ...`."""
        learners = [a for a, on in zip(AGENTS, self.learning(phase)) if on]
        start = self.starts[phase]
        given = "".join(f", {key} {_number(getattr(self.phases[phase], key))}" for key in START_KEYS[1:]
                        if getattr(self.phases[phase], key) is not None)
        return (f"phase {phase} (from iteration {start} = env step {start * self.steps_per_iteration:,}{given}): "
                f"learning {', '.join(learners) or 'nobody'}")
