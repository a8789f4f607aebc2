"""Gait terms of the reward, off by default: a per-joint penalty for leaning on a joint limit, a shared bonus
each time the legs pass each other, a shared penalty for the hips' running offset, a shared reward for legs
that take turns in front while the walker moves forward, a shared penalty for steps with both feet off the
ground, and a shared reward for feet that take turns on the ground in time with the reference clock.

Every walker this project trained on the native reward limps: one hip sits at its joint limit for the whole
episode and the other leg does the stepping, so the legs never pass each other (the limping leg may still tap
the ground, so alternating touch-downs would not tell the limp from a walk). These terms price exactly
that (`RewardWeights.limit`, `.alternation`, `.offset`, `.stride`, `.flight`, `.footfall` and `.hip_tracking`)::

    r_i += - w_limit * 1[joint j(i) within LIMIT_MARGIN of a limit]       (per agent: its own joint)
         + w_alternation * 1[the hips passed each other at this step]    (shared)
         - w_offset * |moving average of hip_0 - hip_1|                  (shared)
         + w_stride * min(lead_0, lead_1) * clip(v_x / STRIDE_SPEED, 0, 1)   (shared)
         - w_flight * 1[neither lower leg touches the ground]            (shared)
         + w_footfall * sin(2 pi phase) * (c_0 - c_1) * clip(v_x / STRIDE_SPEED, 0, 1)   (shared)
         + w_hip_tracking * exp(-((hip_0 - hip_1 - d_ref(phase)) / HIP_TRACKING_WIDTH)^2)   (shared)

The limit penalty unpins the hips, but the walkers it trained then swing both hips around a forward and a
backward mean, the front leg always in front, and a crossing bonus is too rare an event to move them out of
that gait (issue 21). The offset term prices the gap between the two means at every step: an exponential
moving average of hip_0 - hip_1 over about OFFSET_STEPS steps (one second, a stride or more), whose magnitude is
~0 for legs that swing around the same mean and the gap for a front leg that stays in front
(`HipOffsetTracker`).

A strong offset penalty centres the legs, but the walkers it trained scissored them in place for the crossing
bonus, or moved them into phase (no offset to pay); neither walks (issue 21). The stride term is dense where the
crossing bonus is an event, and pays for what both lack: lead_0 and lead_1 are moving averages (over OFFSET_STEPS)
of how far hip_0 is in front of hip_1 (max(hip_0 - hip_1, 0)) and how far hip_1 is in front of hip_0. Their
minimum is ~0 for a front leg that stays in front, for legs in phase and for standing, and grows with the swing of
legs that take turns in front; the factor on the hull's forward speed (observation entry 2, full from
STRIDE_SPEED) takes it away from legs scissored in place (`HipStrideTracker`).

The first walker the stride term trained passed its legs in the air: it leapt, both feet landing together about
once a second, each on the ground a quarter of the time. A walk, the fly's or a person's, always has a foot on
the ground; the flight term prices the steps that have none (`in_flight`).

The footfall term is a periodic reward in the manner of Siekmann et al. (ICRA 2021, "Sim-to-real learning of all
common bipedal gaits via periodic reward composition"): a clock (the reference phase, in the agents' observations
with `include_phase_in_obs`) says which foot should be on the ground, leg 0 in the first half of each cycle and
leg 1 in the second, and the walker earns sin(2 pi phase) * (c_0 - c_1) for following it (c_i the lower leg's
contact, 1 or 0): up to 1 with the right foot alone on the ground, as much lost with the wrong one, 0 with both
or neither, and 0 near the half-cycle switches, where the sine crosses zero. The forward-speed factor of the
stride term keeps it from paying for stepping in place (`footfall`).

The pose term of eq. 1 is flat: a hip 0.7 rad off the reference still earns exp(2 cos 0.7 - 2) = 0.63 of it, and
the walkers that imitate the alternating reference kept a front leg 0.5-1.1 rad ahead (issue 36). The
hip-tracking term rewards the one quantity that tells a walk from that skip, the hips' difference, with a narrow
kernel: exp(-((d - d_ref) / HIP_TRACKING_WIDTH)^2), d = hip_0 - hip_1 and d_ref the reference gait's at the step's
phase (0.37 at 0.15 rad off, 0.0 at 0.7 rad; `hip_tracking`, which needs the reference: `GaitSignals(n,
reference)`).

The hips pass each other when hip_0 - hip_1 goes from below -CROSSING_BAND to above +CROSSING_BAND or back (the
band keeps a jitter around equal angles from earning anything); `HipCrossingTracker` remembers each
environment's last side and starts each episode from its first observation.

Both env paths compute the signals through one `GaitSignals` (a batch of environments; the single-env path is a
batch of one), and `rewards.gait_rewards` weighs them. Each gait term is declared once, in
`envs.declarations.REWARD_TERMS` (its weight, default, valid range and doc), and names its signal in `SIGNALS`
here: a new term is its signal and that one entry.
"""

from __future__ import annotations

import functools

import numpy as np

from envs.declarations import GAIT_TERMS

from .spec import HULL_VX, JOINT_ANGLE, LEG_CONTACT

LIMIT_MARGIN = 0.05  # rad


@functools.lru_cache(maxsize=1)
def joint_limits() -> tuple[np.ndarray, np.ndarray]:
    """Each joint's (lower, upper) angle limit as the observation reports the angle, in `AGENTS` order (rad).

    Read from gymnasium's BipedalWalker: its Box2D revolute joints' `lowerLimit` / `upperLimit` (the walker
    creates the joints hip_0, knee_0, hip_1, knee_1, see `envs.joint_walker.spec`), shifted by the offset the
    observation adds to each joint angle (the knees' +1), measured as observation minus joint angle after a reset.
    """
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalker

    walker = BipedalWalker()
    try:
        obs, _ = walker.reset(seed=0)
        joints = walker.joints
        offset = np.round(obs[JOINT_ANGLE].astype(np.float64) - [j.angle for j in joints], 5)
        lower = np.round(np.array([j.lowerLimit for j in joints]), 6) + offset
        upper = np.round(np.array([j.upperLimit for j in joints]), 6) + offset
    finally:
        walker.close()
    return lower, upper


def at_limit(angles: np.ndarray, margin: float = LIMIT_MARGIN) -> np.ndarray:
    """1.0 where a joint angle (..., 4 in AGENTS order) is within `margin` of one of its limits, else 0.0."""
    lower, upper = joint_limits()
    angles = np.asarray(angles, dtype=np.float64)
    return ((angles <= lower + margin) | (angles >= upper - margin)).astype(np.float64)


CROSSING_BAND = 0.25  # rad


OFFSET_STEPS = 50  # steps (1 s at the walker's 50 Hz)

# Observation entry 2 is 0.12 x the hull's speed in walker units per second: 0.3 is ~2.5 units/s, the pace of a
# walker that covers the course (~84 units) in about two thirds of the 1,600-step limit; the walkers of this
# project that return ~310 go at ~0.65.
STRIDE_SPEED = 0.3
#: Width (rad) of the hip-tracking kernel: issue 36 asks for 0.1-0.2 rad, narrow against eq. 1's flat pose term.
HIP_TRACKING_WIDTH = 0.15


def hip_difference(obs: np.ndarray) -> np.ndarray:
    """hip_0 - hip_1 (rad) per environment, from observations with one row per env."""
    obs = np.asarray(obs, dtype=np.float64)
    return obs[:, JOINT_ANGLE[0]] - obs[:, JOINT_ANGLE[2]]


def _restart(state: np.ndarray, start: np.ndarray, envs: np.ndarray | None) -> None:
    """Set each new episode's `state` to its `start` value: all envs, or those where `envs` is True."""
    if envs is None:
        state[:] = start
    else:
        state[envs] = start[envs]


def footfall(obs: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Per environment: sin(2 pi phase) * (c_0 - c_1) * clip(v_x / STRIDE_SPEED, 0, 1), the feet following the
    clock (leg 0 on the ground in the first half of a cycle, leg 1 in the second; module docstring)."""
    obs = np.asarray(obs, dtype=np.float64)
    contact = (obs[:, LEG_CONTACT[0]] > 0.5).astype(np.float64) - (obs[:, LEG_CONTACT[1]] > 0.5)
    pace = np.clip(obs[:, HULL_VX] / STRIDE_SPEED, 0.0, 1.0)
    return np.sin(2.0 * np.pi * np.asarray(phase, dtype=np.float64)) * contact * pace


def hip_tracking(obs: np.ndarray, reference_difference: np.ndarray) -> np.ndarray:
    """Per environment: exp(-((hip_0 - hip_1 - d_ref) / HIP_TRACKING_WIDTH)^2), `reference_difference` the
    reference gait's hip_0 - hip_1 at each env's phase (module docstring)."""
    error = (hip_difference(obs) - np.asarray(reference_difference, dtype=np.float64)) / HIP_TRACKING_WIDTH
    return np.exp(-error * error)


def in_flight(obs: np.ndarray) -> np.ndarray:
    """1.0 per environment (one row of `obs` each) whose lower legs both lack ground contact, else 0.0."""
    obs = np.asarray(obs, dtype=np.float64)
    return ((obs[:, LEG_CONTACT[0]] <= 0.5) & (obs[:, LEG_CONTACT[1]] <= 0.5)).astype(np.float64)


class HipOffsetTracker:
    """Per environment: an exponential moving average of hip_0 - hip_1 (rad), smoothing factor 1 / OFFSET_STEPS,
    started at each episode's first observation."""

    def __init__(self, num_envs: int, reference=None) -> None:
        self.mean = np.zeros(num_envs, dtype=np.float64)

    def reset(self, obs: np.ndarray, envs: np.ndarray | None = None) -> None:
        """Start new episodes from their first observations (all envs, or those where `envs` is True)."""
        _restart(self.mean, hip_difference(obs), envs)

    def step(self, obs: np.ndarray, phase: np.ndarray | None = None) -> np.ndarray:
        """|running mean of hip_0 - hip_1| per environment after the step to observation `obs` (rad)."""
        self.mean += (hip_difference(obs) - self.mean) / OFFSET_STEPS
        return np.abs(self.mean)


class HipCrossingTracker:
    """Per environment: which side of the other hip hip_0 was on last (+1 in front, -1 behind, 0 not yet)."""

    def __init__(self, num_envs: int, reference=None) -> None:
        self.side = np.zeros(num_envs, dtype=np.int64)

    @staticmethod
    def _side(obs: np.ndarray) -> np.ndarray:
        difference = hip_difference(obs)
        return np.where(difference > CROSSING_BAND, 1, np.where(difference < -CROSSING_BAND, -1, 0))

    def reset(self, obs: np.ndarray, envs: np.ndarray | None = None) -> None:
        """Start new episodes from their first observations (all envs, or those where `envs` is True)."""
        _restart(self.side, self._side(obs), envs)

    def step(self, obs: np.ndarray, phase: np.ndarray | None = None) -> np.ndarray:
        """1.0 per environment whose step (observation `obs`, one row per env) completes a crossing of the hips."""
        side = self._side(obs)
        crossed = (side != 0) & (self.side != 0) & (side != self.side)
        self.side = np.where(side != 0, side, self.side)
        return crossed.astype(np.float64)


class HipStrideTracker:
    """Per environment: moving averages (smoothing factor 1 / OFFSET_STEPS) of hip_0's lead over hip_1 and of
    hip_1's lead over hip_0 (rad), started at each episode's first observation."""

    def __init__(self, num_envs: int, reference=None) -> None:
        self.leads = np.zeros((num_envs, 2), dtype=np.float64)

    @staticmethod
    def _leads(obs: np.ndarray) -> np.ndarray:
        difference = hip_difference(obs)
        return np.stack([np.maximum(difference, 0.0), np.maximum(-difference, 0.0)], axis=1)

    def reset(self, obs: np.ndarray, envs: np.ndarray | None = None) -> None:
        """Start new episodes from their first observations (all envs, or those where `envs` is True)."""
        _restart(self.leads, self._leads(obs), envs)

    def step(self, obs: np.ndarray, phase: np.ndarray | None = None) -> np.ndarray:
        """min(lead_0, lead_1) x clip(v_x / STRIDE_SPEED, 0, 1) per environment after the step to `obs` (rad)."""
        self.leads += (self._leads(obs) - self.leads) / OFFSET_STEPS
        forward = np.clip(np.asarray(obs, dtype=np.float64)[:, HULL_VX] / STRIDE_SPEED, 0.0, 1.0)
        return self.leads.min(axis=1) * forward


class HipTrackingSignal:
    """Per environment: `hip_tracking` against the reference gait's hip_0 - hip_1 at each step's phase (no signal
    without a reference)."""

    def __init__(self, num_envs: int, reference=None) -> None:
        # The reference gait's hip_0 - hip_1 per phase index.
        self._reference_difference = None if reference is None else (
            reference.joint_angles[:, 0].astype(np.float64) - reference.joint_angles[:, 2])

    def reset(self, obs: np.ndarray, envs: np.ndarray | None = None) -> None:
        """Nothing to restart: the signal depends on the step alone."""

    def step(self, obs: np.ndarray, phase: np.ndarray) -> np.ndarray | None:
        if self._reference_difference is None:
            return None
        cycle = len(self._reference_difference)
        index = np.rint(np.asarray(phase, dtype=np.float64) * cycle).astype(np.int64) % cycle  # phase = p / T
        return hip_tracking(obs, self._reference_difference[index])


def stateless(signal):
    """A signal class for `signal(obs, phase)`, a function of each step's observation and phase alone."""

    class Stateless:
        def __init__(self, num_envs: int, reference=None) -> None:
            pass

        def reset(self, obs: np.ndarray, envs: np.ndarray | None = None) -> None:
            """Nothing to restart."""

        def step(self, obs: np.ndarray, phase: np.ndarray) -> np.ndarray:
            return signal(obs, phase)

    Stateless.__name__ = Stateless.__qualname__ = f"Stateless[{getattr(signal, '__name__', 'signal')}]"
    return Stateless


#: Signal name (a gait term's `signal` in `envs.declarations.REWARD_TERMS`) -> its class, built as
#: `Signal(num_envs, reference)` for a batch of environments, with `reset(obs, envs)` at each episode's start
#: and `step(obs, phase)` giving the signal after each step: ``(n, 4)`` per joint or ``(n,)`` shared, or None
#: where there is none (`hip_tracking` without a reference).
SIGNALS = {
    "at_limit": stateless(lambda obs, phase: at_limit(np.asarray(obs)[:, JOINT_ANGLE])),
    "alternation": HipCrossingTracker,
    "offset": HipOffsetTracker,
    "stride": HipStrideTracker,
    "flight": stateless(lambda obs, phase: in_flight(obs)),
    "footfall": stateless(footfall),
    "hip_tracking": HipTrackingSignal,
}


class GaitSignals:
    """The gait terms' signals for a batch of environments, from each step's observations: one `SIGNALS` entry per
    gait term of `envs.declarations.GAIT_TERMS` (the trackers among them restart with each episode)."""

    def __init__(self, num_envs: int, reference=None) -> None:
        self._signals = {term.signal: SIGNALS[term.signal](num_envs, reference) for term in GAIT_TERMS}

    def reset(self, obs: np.ndarray, envs: np.ndarray | None = None) -> None:
        """Start new episodes from their first observations (all envs, or those where `envs` is True)."""
        for signal in self._signals.values():
            signal.reset(obs, envs)

    def step(self, obs: np.ndarray, phase: np.ndarray) -> dict[str, np.ndarray]:
        """The signals after the step to observation `obs` (one row per env) at reference phase `phase` ``(n,)``:
        ``at_limit`` ``(n, 4)`` per joint, ``alternation``, ``offset``, ``stride``, ``flight``, ``footfall`` and (with
        a reference) ``hip_tracking`` ``(n,)`` shared (the module docstring's terms)."""
        signals = {}
        for name, signal in self._signals.items():
            value = signal.step(obs, phase)
            if value is not None:
                signals[name] = value
        return signals
