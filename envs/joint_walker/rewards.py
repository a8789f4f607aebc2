"""Per-agent rewards: native task, goal (report eq. 2) and per-joint imitation (eq. 1).

For agent ``i`` (its own joint ``j(i)``), at every step::

    r_i = w_native * r_native
        + w_goal * r_G
        + w_imitation * (w_pose * r_P,i + w_velocity * r_V,i)
        - w_limit * L_i + w_alternation * A - w_offset * O + w_stride * S - w_flight * F
        + w_footfall * C + w_hip_tracking * H         (gait terms, off by default)

    r_native = BipedalWalker's own reward (shared, undivided: with w_native = 1
               every agent's return equals the single-agent gym return)
    r_G      = exp(-4 * max(v_ref - v_x, 0))                               (eq. 2)
    r_P,i    = exp(-[(cos th - cos th_ref)^2 + (sin th - sin th_ref)^2])   (eq. 1, joint j(i))
    r_V,i    = exp(-1.5 * (dth - dth_ref)^2)                               (eq. 1, joint j(i))
    L_i      = 1 if joint j(i) is within 0.05 rad of a joint limit, else 0
    A        = 1 at the step the hips pass each other (hip_0 - hip_1 changes side), else 0
    O        = |moving average of hip_0 - hip_1| (rad): the hips' running offset
               (:mod:`envs.joint_walker.gait_terms`)
    S        = min(moving average of hip_0's lead over hip_1, of hip_1's over hip_0) (rad)
               x clip(v_x / 0.3, 0, 1): legs that take turns in front while moving forward
    F        = 1 while neither lower leg touches the ground, else 0
    C        = sin(2 pi phase) x (c_0 - c_1) x clip(v_x / 0.3, 0, 1): the feet take turns on the ground in
               time with the reference phase (c_i: lower leg i's contact, 1 or 0)

All quantities are in gym observation units: ``v_x`` is observation entry 2,
``th``/``dth`` the joint's angle/speed entries (knee angles carry gym's +1
offset, which cancels in eq. 1 because only the angle difference matters), and
the reference values come from a :class:`~envs.joint_walker.reference.ReferenceGait`
at the current phase.

Eq. 2 variant: the report's text uses the *linear* shortfall
``max(v_ref - v_x, 0)``; its code squared it. We implement the text (linear):
it keeps a non-vanishing gradient close to the target speed, where the squared
form is flat, and it is the equation the report documents.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, field, fields, make_dataclass

import numpy as np

from envs.declarations import GAIT_TERMS, REWARD_TERMS

from .spec import AGENTS, HULL_VX, JOINT_ANGLE, JOINT_SPEED


class _RewardWeightsMethods:
    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool):
                raise TypeError(f"RewardWeights.{f.name} must be a number, got {value!r}")
            if not np.isfinite(value):
                raise ValueError(f"RewardWeights.{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))

    @classmethod
    def coerce(cls, value: RewardWeights | Mapping[str, float]) -> RewardWeights:
        """Accept a RewardWeights or a mapping of its fields (e.g. from a YAML config)."""
        if isinstance(value, RewardWeights):
            return value
        if isinstance(value, Mapping):
            unknown = set(value) - {f.name for f in fields(cls)}
            if unknown:
                raise ValueError(f"unknown reward weight(s) {sorted(unknown)}; known: {[f.name for f in fields(cls)]}")
            return cls(**value)
        raise TypeError(f"expected RewardWeights or a mapping of its fields, got {type(value).__name__}")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


RewardWeights = make_dataclass(
    "RewardWeights", [(term.name, float, field(default=term.default)) for term in REWARD_TERMS],
    bases=(_RewardWeightsMethods,), frozen=True)
RewardWeights.__module__ = __name__  # make_dataclass names the caller only from Python 3.12 on (pickling needs it)
RewardWeights.__doc__ = """Weights of one agent's reward terms (see the module docstring), one field per
:data:`envs.declarations.REWARD_TERMS` entry, in that order, with its default.

The default is the native BipedalWalker task. The report's best imitation
settings were ``imitation`` in [0.7, 0.9], ``goal`` in [0.1, 0.3],
``pose = 0.7``, ``velocity = 0.3`` (see :data:`SEED_IMITATION_WEIGHTS`).
"""


#: The report's best imitation setting (section 3.2.2), middle of its ranges, no native reward.
SEED_IMITATION_WEIGHTS = RewardWeights(native=0.0, goal=0.2, imitation=0.8, pose=0.7, velocity=0.3)

_FIELD_NAMES = frozenset(f.name for f in fields(RewardWeights))


def resolve_weights(
    weights: RewardWeights | Mapping | None,
    current: Mapping[str, RewardWeights] | None = None,
) -> dict[str, RewardWeights]:
    """Per-agent weights from one RewardWeights (all agents) or a per-agent mapping.

    A per-agent mapping may name only some agents; the others keep ``current``
    (or the default weights). A mapping whose keys are RewardWeights fields is
    read as one RewardWeights for every agent.
    """
    out = dict(current) if current is not None else {a: RewardWeights() for a in AGENTS}
    if weights is None:
        return out
    if isinstance(weights, RewardWeights) or (
        isinstance(weights, Mapping) and weights and set(weights) <= _FIELD_NAMES
    ):
        one = RewardWeights.coerce(weights)
        return {a: one for a in AGENTS}
    if not isinstance(weights, Mapping):
        raise TypeError(f"reward weights must be RewardWeights or dict[agent, RewardWeights], got {type(weights).__name__}")
    unknown = set(weights) - set(AGENTS)
    if unknown:
        raise ValueError(f"reward weights for unknown agent(s) {sorted(unknown)}; agents are {list(AGENTS)}")
    for agent, w in weights.items():
        out[agent] = RewardWeights.coerce(w)
    return out


class WeightTable:
    """Per-agent weights as arrays in AGENTS order, pre-multiplied for the hot path: `native`, `goal`, `pose` and
    `velocity` (the base terms), and `gait[name]` for every gait term of :data:`envs.declarations.GAIT_TERMS`."""

    __slots__ = ("native", "goal", "pose", "velocity", "gait", "gait_on", "weights", "rows")

    def __init__(self, weights: Mapping[str, RewardWeights]):
        self.weights = dict(weights)
        w = [self.weights[a] for a in AGENTS]
        self.native = np.array([x.native for x in w])
        self.goal = np.array([x.goal for x in w])
        # w_I * w_P and w_I * w_V: the imitation weight folds into the two terms.
        self.pose = np.array([x.imitation * x.pose for x in w])
        self.velocity = np.array([x.imitation * x.velocity for x in w])
        self.gait = {term.name: np.array([getattr(x, term.name) for x in w]) for term in GAIT_TERMS}
        self.gait_on = any(bool(weight.any()) for weight in self.gait.values())
        """Whether any gait term is on (off: the rewards are computed exactly as without them)."""
        # The same numbers as Python floats, one (native, goal, pose, velocity) row per agent,
        # for the single-environment path.
        self.rows = tuple(zip(*(v.tolist() for v in (self.native, self.goal, self.pose, self.velocity))))


def goal_reward(vx: np.ndarray | float, mean_speed: float) -> np.ndarray:
    """Eq. 2 (the report's text, linear shortfall): ``exp(-4 max(v_ref - v_x, 0))``."""
    return np.exp(-4.0 * np.maximum(mean_speed - np.asarray(vx, dtype=np.float64), 0.0))


def pose_reward(angle: np.ndarray, ref_angle: np.ndarray) -> np.ndarray:
    """Eq. 1 pose term for single joints: ``exp(-[(cos a - cos r)^2 + (sin a - sin r)^2])``.

    Computed as ``exp(2 cos(a - r) - 2)``: the squared chord between two unit
    vectors is ``2 - 2 cos(a - r)``, one cosine instead of four trig calls.
    """
    return np.exp(2.0 * np.cos(np.asarray(angle, dtype=np.float64) - ref_angle) - 2.0)


def velocity_reward(speed: np.ndarray, ref_speed: np.ndarray) -> np.ndarray:
    """Eq. 1 velocity term for single joints: ``exp(-1.5 (v - v_ref)^2)``."""
    d = np.asarray(speed, dtype=np.float64) - ref_speed
    return np.exp(-1.5 * d * d)


def combine(
    table: WeightTable,
    native: np.ndarray,
    goal: np.ndarray,
    pose: np.ndarray,
    velocity: np.ndarray,
) -> np.ndarray:
    """Per-agent rewards ``(..., 4)`` from shared ``native``/``goal`` ``(...)`` and per-joint terms ``(..., 4)``."""
    native = np.asarray(native, dtype=np.float64)[..., None]
    goal = np.asarray(goal, dtype=np.float64)[..., None]
    return table.native * native + table.goal * goal + table.pose * pose + table.velocity * velocity


def gait_rewards(table: WeightTable, signals: Mapping[str, np.ndarray]) -> np.ndarray:
    """The gait terms ``(n, 4)``, in :data:`envs.declarations.GAIT_TERMS` order: ``-w_limit * L_i + w_alternation
    * A - w_offset * O + w_stride * S - w_flight * F + w_footfall * C + w_hip_tracking * H`` (a penalty subtracted,
    a bonus or reward added) from the signals of :class:`envs.joint_walker.gait_terms.GaitSignals` (per joint
    ``(n, 4)`` like ``at_limit``, or shared ``(n,)``)."""
    total = None
    for term in GAIT_TERMS:
        signal = np.asarray(signals[term.signal], dtype=np.float64)
        if signal.ndim == 1:  # shared by every agent
            signal = signal[:, None]
        weight = table.gait[term.name]
        # -(w * s) is (-w) * s exactly, and a - b is a + (-b): the same sums, bit for bit, as writing them out.
        weighted = (-weight if term.sign < 0 else weight) * signal
        total = weighted if total is None else total + weighted
    return total


_JOINT_ANGLE = tuple(JOINT_ANGLE.tolist())
_JOINT_SPEED = tuple(JOINT_SPEED.tolist())


def step_rewards(
    table: WeightTable,
    obs: Sequence[float],
    native: float,
    ref_angles: Sequence[float],
    ref_speeds: Sequence[float],
    mean_speed: float,
) -> tuple[list[float], float, list[float], list[float]]:
    """One environment's rewards with Python floats: ``(per-agent totals, goal, pose, velocity)``.

    The same equations as :func:`goal_reward`, :func:`pose_reward`,
    :func:`velocity_reward` and :func:`combine` (tests hold them equal). NumPy's
    per-call overhead on 4-element arrays is several times the arithmetic, and
    the single-environment ``parallel_env`` is held to 0.9x the raw
    BipedalWalker's speed; the vector env uses the array versions.
    """
    exp, cos = math.exp, math.cos
    goal = exp(-4.0 * max(mean_speed - obs[HULL_VX], 0.0))
    totals, pose, vel = [], [], []
    # A plain loop: measured faster than three list comprehensions on Python 3.11.
    for (w_native, w_goal, w_pose, w_vel), ia, isp, ra, rs in zip(table.rows, _JOINT_ANGLE, _JOINT_SPEED, ref_angles, ref_speeds):
        p = exp(2.0 * cos(obs[ia] - ra) - 2.0)
        d = obs[isp] - rs
        v = exp(-1.5 * d * d)
        pose.append(p)
        vel.append(v)
        totals.append(w_native * native + w_goal * goal + w_pose * p + w_vel * v)
    return totals, goal, pose, vel
