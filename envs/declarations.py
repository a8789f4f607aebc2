"""The walker's reward terms and body parameters, each declared once.

Everything that names a reward term or a body parameter reads it from here: the config schema (`reward.*` and
`env.body.*` in `decentral.config.schema`, with their docs) and its validation ranges (`decentral.config.validation`),
the per-agent reward weights and their table, which both env paths weigh the terms with
(`envs.joint_walker.rewards`), and the body and body ranges of a changing body (`envs.joint_walker.body`).

- A new gait term of the reward is its signal (a function or tracker in `envs/joint_walker/gait_terms.py`, listed in
  its `SIGNALS`) and one `RewardTerm` here.
- A new body parameter is one `BodyParameter` here and what applies it to the walker (`PerturbedWalker` in
  `envs/joint_walker/body.py`).

Plain Python that imports nothing of the project (nor numpy): the config layer reads it without loading the
environments.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class RewardTerm:
    """One weight of an agent's reward (`reward.<name>` in a config, `RewardWeights.<name>`)."""

    name: str
    default: float
    """The weight when a config does not set it."""
    kind: Literal["base", "penalty", "bonus", "reward"]
    """`base`: a term of the native task or report eqs. 1-2 (`rewards.combine`, any finite weight); the gait terms
    are a `penalty` (subtracted: - weight x signal), a `bonus` (an event) or a `reward` (added), each weight >= 0."""
    doc: str
    """What the term is, for the docs' configuration table."""
    signal: str | None = None
    """A gait term's signal in `gait_terms.SIGNALS` (`at_limit` for `limit`); the env infos report it as
    `reward_<signal>`."""

    @property
    def is_gait(self) -> bool:
        return self.kind != "base"

    @property
    def sign(self) -> float:
        """+1 or -1: how the gait term's weighted signal enters the reward."""
        return -1.0 if self.kind == "penalty" else 1.0

    @property
    def valid_range(self) -> tuple[Callable[[float], bool], str] | None:
        """(predicate, what is expected) for a gait term's weight; None for a base term (any finite weight)."""
        if not self.is_gait:
            return None
        return (lambda v: 0 <= v < math.inf), f"a finite number >= 0 (a {self.kind} weight)"


_GAIT_LINK = "`envs.joint_walker.gait_terms`"

REWARD_TERMS: tuple[RewardTerm, ...] = (
    RewardTerm("native", 1.0, "base",
               "Weight of BipedalWalker's own (shared) reward: forward progress, torque cost, fall penalty."),
    RewardTerm("goal", 0.0, "base", "w_G: weight of the goal reward (equation 2)."),
    RewardTerm("imitation", 0.0, "base", "w_I: weight of the imitation reward (equation 1)."),
    RewardTerm("pose", 0.7, "base", "w_P: pose term inside the imitation reward."),
    RewardTerm("velocity", 0.3, "base", "w_V: velocity term inside the imitation reward."),
    RewardTerm("limit", 0.0, "penalty",
               f"Gait term: penalty per step on each joint's agent while its joint is within 0.05 rad of a joint "
               f"limit ({_GAIT_LINK}; the limp pins one hip there).", signal="at_limit"),
    RewardTerm("alternation", 0.0, "bonus",
               "Gait term: shared bonus each time the hips pass each other (hip_0 - hip_1 changes side by more than "
               "0.25 rad), which a limping walker never does.", signal="alternation"),
    RewardTerm("offset", 0.0, "penalty",
               "Gait term: shared penalty per step of the hips' running offset, |moving average of hip_0 - hip_1| "
               "over about a second (rad): a walk whose front leg stays in front pays it at every step, an "
               "alternating one ~0.", signal="offset"),
    RewardTerm("stride", 0.0, "reward",
               "Gait term: shared reward per step for legs that take turns in front while the walker moves forward: "
               "min(moving average of hip_0's lead over hip_1, of hip_1's lead over hip_0) over about a second (rad), "
               "times the hull's forward speed as a fraction of 0.3 (observation units, capped at 1). ~0 for a front "
               "leg that stays in front, for legs in phase, for standing and for legs scissored in place.",
               signal="stride"),
    RewardTerm("flight", 0.0, "penalty",
               "Gait term: shared penalty per step with neither lower leg on the ground (a leap; a walk always has a "
               "foot down).", signal="flight"),
    RewardTerm("footfall", 0.0, "reward",
               "Gait term: shared reward per step for feet that take turns on the ground in time with the reference "
               "phase (leg 0 in the first half of each cycle, leg 1 in the second): sin(2 pi phase) x (contact_0 - "
               "contact_1) x the hull's forward speed as a fraction of 0.3 (capped at 1). Pair it with "
               "`env.include_phase_in_obs: true`, so that the agents see the clock.", signal="footfall"),
    RewardTerm("hip_tracking", 0.0, "reward",
               "Gait term: shared reward per step for tracking the reference gait's hip_0 - hip_1 at the step's "
               "phase with a narrow kernel, exp(-((d - d_ref) / 0.15 rad)^2): a front leg that stays 0.7 rad ahead "
               "earns nothing of it, where eq. 1's pose term still pays 0.63.", signal="hip_tracking"),
)

GAIT_TERMS: tuple[RewardTerm, ...] = tuple(term for term in REWARD_TERMS if term.is_gait)


MIN_SEGMENT_SCALE = 0.01
MAX_PUSH_STEP = 1_000_000
MAX_ACTION_DELAY = 1000


@dataclass(frozen=True)
class BodyParameter:
    """One property of the walker's body or one disturbance (`env.body.<config_key>`, `Body.<name>`,
    `BodyRanges.<name>`)."""

    name: str
    config_key: str
    native: float | int
    """The native walker's value (`Body()`); -1 for `push_step` (no push)."""
    config_default: float | int | tuple
    """The config's default: a range [low, high] for a drawn parameter, else the value."""
    check: Callable[[float], bool]
    """Whether one value (a range's end, or the value) is one the walker can have."""
    expected: str
    """What `check` accepts, for the errors."""
    doc: str
    """For the docs' configuration table."""
    parts: Literal["segment", "joint"] | None = None
    """One value per leg segment or per joint (4), or one for the whole walker (None)."""
    drawn: bool = True
    """Drawn per episode from a range [low, high] (False: one fixed value for every episode)."""
    integer: bool = False


BODY_PARAMETERS: tuple[BodyParameter, ...] = (
    # Box2D asserts (`area > b2_epsilon`) on a leg box scaled to almost nothing: the lower end is what it builds.
    BodyParameter("length", "length_scale", 1.0, (1.0, 1.0), lambda v: MIN_SEGMENT_SCALE <= v < math.inf,
                  f"a finite scale >= {MIN_SEGMENT_SCALE} (a leg segment needs a size Box2D can build)",
                  "Length scale of each leg segment (upper and lower leg of both legs).", parts="segment"),
    BodyParameter("width", "width_scale", 1.0, (1.0, 1.0), lambda v: MIN_SEGMENT_SCALE <= v < math.inf,
                  f"a finite scale >= {MIN_SEGMENT_SCALE} (a leg segment needs a size Box2D can build)",
                  "Width scale of each leg segment (the mass follows the area).", parts="segment"),
    BodyParameter("strength", "strength_scale", 1.0, (1.0, 1.0), lambda v: 0 <= v < math.inf, "a finite scale >= 0",
                  "Motor torque scale of each joint.", parts="joint"),
    BodyParameter("friction", "friction_scale", 1.0, (1.0, 1.0), lambda v: 0 <= v < math.inf, "a finite scale >= 0",
                  "Ground friction scale."),
    BodyParameter("hull_mass", "hull_mass_scale", 1.0, (1.0, 1.0), lambda v: 0 < v < math.inf, "a finite scale > 0",
                  "Hull mass scale."),
    BodyParameter("push_impulse", "push_impulse", 0.0, (0.0, 0.0), lambda v: -math.inf < v < math.inf,
                  "a finite impulse (N s)",
                  "Horizontal impulse on the hull once per episode, N s (+ forward; the hull is ~5.4 kg)."),
    BodyParameter("push_step", "push_step", -1, (100, 400), lambda v: 0 <= v <= MAX_PUSH_STEP,
                  f"a step in [0, {MAX_PUSH_STEP:,}]", "Step at which the push comes (drawn in [low, high]).",
                  integer=True),
    BodyParameter("obs_noise", "obs_noise", 0.0, 0.0, lambda v: 0 <= v < math.inf, "a finite standard deviation >= 0",
                  "Standard deviation of Gaussian noise on every continuous observation entry.", drawn=False),
    BodyParameter("action_delay", "action_delay", 0, 0, lambda v: 0 <= v <= MAX_ACTION_DELAY,
                  f"a number of steps in [0, {MAX_ACTION_DELAY}]", "Steps between an action and its effect.",
                  drawn=False, integer=True),
)
