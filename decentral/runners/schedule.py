"""Per-joint reward schedules: which agents learn, and with which reward weights, at each iteration.

A schedule is a list of phases, each active from its start until the next one. A phase starts at a
training iteration (`start_iteration`), at an env step (`start_step`) or at a fraction of the run's budget
(`start_fraction`, of `run.iterations * num_envs * num_steps_per_env` env steps): exactly one of the three.
Steps and fractions keep their meaning when `num_envs` or `num_steps_per_env` changes; `resolve_phase_starts`
turns all three into iterations, the first iteration whose env-step count (the env steps collected before it
starts, `iteration * steps_per_iteration`) reaches the start. A phase names the agents that learn (`hip_0`,
or the groups `hip`, `knee`, `all`) and may override reward weights per agent or group; everything else
takes the `reward` section's defaults. Later names in `weights` win over earlier ones, and an agent's own
name wins over its group.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from fractions import Fraction

import numpy as np

from decentral.config import Config, PhaseConfig, RewardConfig, ScheduleConfig
from decentral.errors import UserError
from envs.joint_walker import AGENTS, RewardWeights

START_KEYS = ("start_iteration", "start_step", "start_fraction")
_EXPECTED = "exactly one of `start_iteration`, `start_step`, `start_fraction`"


def agents_in(name: str) -> list[str]:
    """Agents named by an agent name or a group (`hip`, `knee`, `all`)."""
    if name == "all":
        return list(AGENTS)
    if name in AGENTS:
        return [name]
    return [agent for agent in AGENTS if agent.split("_")[0] == name]


def start_key(phase: PhaseConfig, index: int, source: str) -> str:
    """The one start key `phase` gives, range-checked; a one-line error naming the phase otherwise."""
    given = [key for key in START_KEYS if getattr(phase, key) is not None]
    where = f"`schedule.phases[{index}]` in {source}"
    if not given:
        raise UserError(f"{where} gives no start: expected {_EXPECTED}")
    if len(given) > 1:
        raise UserError(f"{where} gives {' and '.join(f'`{k}`' for k in given)}: expected {_EXPECTED}")
    key = given[0]
    value = getattr(phase, key)
    if key == "start_fraction":
        if not 0.0 <= value < 1.0:  # NaN fails too
            raise UserError(f"`schedule.phases[{index}].start_fraction` in {source} must be in [0, 1) "
                            f"(a fraction of the run's env-step budget), got {value!r}")
    elif value < 0:
        raise UserError(f"`schedule.phases[{index}].{key}` in {source} must be >= 0, got {value}")
    return key


def start_iteration_of(phase: PhaseConfig, key: str, steps_per_iteration: int, iterations: int) -> int:
    """First iteration `i` whose env-step count `i * steps_per_iteration` reaches the phase's start."""
    value = getattr(phase, key)
    if key == "start_iteration":
        return value
    # Exact arithmetic: `start_fraction: 0.1` means one tenth (Fraction of its decimal text), not the float.
    step = Fraction(value) if key == "start_step" else Fraction(str(value)) * iterations * steps_per_iteration
    return math.ceil(step / steps_per_iteration)


def resolve_phase_starts(phases: list[PhaseConfig], steps_per_iteration: int, iterations: int,
                         source: str) -> list[int]:
    """Each phase's first iteration; a one-line error unless the first is 0 and they strictly increase."""
    if not phases:
        raise UserError(f"`schedule.phases` in {source} is empty: it must start with a phase at start_iteration 0")
    keys = [start_key(phase, i, source) for i, phase in enumerate(phases)]
    starts = [start_iteration_of(phase, key, steps_per_iteration, iterations) for phase, key in zip(phases, keys)]
    if starts[0] != 0:
        raise UserError(f"`schedule.phases[0].{keys[0]}` in {source} must be 0, got {getattr(phases[0], keys[0])}: "
                        f"the schedule must start with a phase at start_iteration 0 (or start_step 0, "
                        f"start_fraction 0)")
    for i in range(1, len(phases)):
        if starts[i] <= starts[i - 1]:
            raise UserError(
                f"`schedule.phases[{i}].{keys[i]}` in {source} ({getattr(phases[i], keys[i])!r}) resolves to "
                f"iteration {starts[i]} (env step {starts[i] * steps_per_iteration:,}), not after phase {i - 1}'s "
                f"iteration {starts[i - 1]}: phases must start at strictly increasing iterations "
                f"({iterations:,} iterations of {steps_per_iteration:,} env steps)")
    return starts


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
