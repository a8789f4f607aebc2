"""Phase arithmetic of a reward schedule: each phase's start (an iteration, an env step or a fraction of the
budget) resolved to the training iteration it begins at.

Config validation, the saved config's schedule note, `ablate`'s checks and the runner's `RewardSchedule` all
call `resolve_phase_starts`, so a start means the same everywhere. This module sits below `decentral.config`
(it only reads the phases' `start_*` fields), so config can use it without importing the runners.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import TYPE_CHECKING

from decentral.errors import UserError

if TYPE_CHECKING:
    from decentral.config import PhaseConfig

START_KEYS = ("start_iteration", "start_step", "start_fraction")
_EXPECTED = "exactly one of `start_iteration`, `start_step`, `start_fraction`"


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
