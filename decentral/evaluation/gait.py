"""Gait measures of an evaluation episode, from its recorded joint angles and ground contacts.

Every measure is taken over the episode's *steady part*: the first `TRANSIENT_FRACTION` (20%) of its steps are
dropped as the start-up transient (the walker drops onto the ground and gets going), the rest is kept
(`steady_part`). Per episode (`episode_gait`):

- per joint: swing amplitude, the 5th-95th percentile range of the angle (rad); time at limit, the fraction of
  steps with the angle within `LIMIT_MARGIN` (0.05 rad) of either of the joint's limits (`joint_limits`, read
  from gymnasium's BipedalWalker);
- per leg (ground contact, BipedalWalker observation indices 8 and 13, `LEG_CONTACT`): duty factor (fraction of
  steps on the ground), touch-downs (off -> on transitions) and stepping frequency (Hz: `FPS` / the mean number
  of steps between consecutive touch-downs; 0 with fewer than two touch-downs);
- between the legs: the hip-hip phase difference, hip_0's minus hip_1's instantaneous phase (the angle of the
  analytic signal of each hip angle minus its mean: `analytic_signal`, what `scipy.signal.hilbert` computes), as a
  circular mean in [0, 2 pi) (pi = anti-phase, the alternating gait; 0 = in phase), and its consistency, the mean
  resultant length in [0, 1] (1 = the same difference at every step);
- how often the legs pass each other: `hip_crossings_hz`, the hip_0 - hip_1 difference going from below
  -`CROSSING_BAND` (0.25 rad) to above +`CROSSING_BAND` or back, per second (the gait reward's crossing,
  `envs.joint_walker.gait_terms`): a walker whose hips swing in anti-phase but with one always ahead scores 0;
- how far apart the hips swing: `hip_offset`, the mean of hip_0 - hip_1 (rad, signed): ~0 for legs that swing
  around the same angle, the gap for a front leg that stays in front;
- a left/right symmetry index per measure, |x_0 - x_1| / (|x_0| + |x_1|) in [0, 1] (0 = both legs equal, 1 =
  one leg's value is 0; 0 when both are 0), of the hip swing, the knee swing and the duty factor, and their mean.

`summarise_gait` averages episodes (circular mean for the phase difference) and `is_alternating` checks the
summary against issue 21's goal of an alternating gait.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.envs.box2d.bipedal_walker import FPS

from envs.joint_walker.gait_terms import CROSSING_BAND, LIMIT_MARGIN, joint_limits  # noqa: F401 (re-exported)
from envs.joint_walker.spec import AGENTS, JOINT_ANGLE

TRANSIENT_FRACTION = 0.2
MIN_PHASE_STEPS = 16  # fewer steady steps than this give no phase (the Hilbert transform needs a few cycles' worth)
LEGS = ("leg_0", "leg_1")
HIPS = (AGENTS.index("hip_0"), AGENTS.index("hip_1"))
KNEES = (AGENTS.index("knee_0"), AGENTS.index("knee_1"))

# Issue 21's goal: both hips swing, in anti-phase, consistently, and no joint leans on its limit; and (found by
# the gait-reward runs, whose front leg stayed in front) the legs pass each other.
MIN_HIP_SWING = 0.5  # rad
PHASE_TARGET, PHASE_TOLERANCE = math.pi, math.pi / 4
MIN_PHASE_RESULTANT = 0.6
MAX_TIME_AT_LIMIT = 0.2
MIN_HIP_CROSSINGS_HZ = 0.5  # the hips pass each other at least once every two seconds

GAIT_KIND = (
    "over each episode's steady part (its first 20% of steps dropped as the start-up transient): per joint "
    "swing_amplitude = 5th-95th percentile range of the angle (rad) and time_at_limit = fraction of steps within "
    "0.05 rad of the joint's lower or upper limit (gymnasium BipedalWalker's joint limits, in observation terms); "
    "per leg duty_factor = fraction of steps with ground contact, touch_downs = off->on contact changes, "
    "stepping_frequency_hz = 50 Hz / mean steps between touch-downs (0 with fewer than 2); hip_phase_difference = "
    "circular mean of hip_0's minus hip_1's Hilbert phase, in [0, 2 pi) rad (pi = anti-phase), "
    "hip_phase_resultant = its mean resultant length (1 = constant difference); hip_crossings_hz = times per "
    "second hip_0 - hip_1 goes from below -0.25 rad to above +0.25 rad or back (the legs passing each other); "
    "hip_offset = mean of hip_0 - hip_1 (rad; ~0 when both hips swing around the same angle); "
    "symmetry_index = |x_0 - x_1| / "
    "(|x_0| + |x_1|) per leg pair (0 = symmetric, 1 = one leg's value is 0) for hip swing, knee swing and duty "
    "factor, and their mean. Over episodes: the mean of each measure, the circular mean of the phase differences; "
    "alternating = the summary meets all of alternating_criteria (issue 21's goal)"
)




def steady_part(length: int, transient_fraction: float = TRANSIENT_FRACTION) -> slice:
    """The steps kept for the gait measures: all but the first `transient_fraction` of `length` steps."""
    return slice(int(math.floor(length * transient_fraction)), length)


def swing_amplitude(angle: np.ndarray) -> float:
    """The 5th-95th percentile range of a joint angle (rad): how far the joint swings, ignoring rare spikes."""
    low, high = np.percentile(angle, [5, 95])
    return float(high - low)


def time_at_limit(angle: np.ndarray, lower: float, upper: float, margin: float = LIMIT_MARGIN) -> float:
    """Fraction of steps with the angle within `margin` of `lower` or `upper` (or beyond: Box2D limits are soft)."""
    angle = np.asarray(angle, dtype=np.float64)
    return float(np.mean((angle <= lower + margin) | (angle >= upper - margin)))


def touch_downs(contact: np.ndarray) -> np.ndarray:
    """Steps at which a leg's contact goes from off to on (the start of its stance)."""
    on = np.asarray(contact) > 0.5
    return np.flatnonzero(on[1:] & ~on[:-1]) + 1


def duty_factor(contact: np.ndarray) -> float:
    """Fraction of steps the leg is on the ground."""
    return float(np.mean(np.asarray(contact) > 0.5))


def stepping_frequency(contact: np.ndarray, fps: float = FPS) -> float:
    """Strides per second: `fps` / the mean number of steps between consecutive touch-downs; 0 with fewer than 2."""
    downs = touch_downs(contact)
    if len(downs) < 2:
        return 0.0
    return float(fps * (len(downs) - 1) / (downs[-1] - downs[0]))


def analytic_signal(x: np.ndarray) -> np.ndarray:
    """x + i H[x] along the last axis, by the FFT: keep the DC (and Nyquist) term, double the positive frequencies,
    drop the negative ones. The same definition as `scipy.signal.hilbert`, with numpy's FFT: importing scipy.signal
    costs ~1 s, and every process that evaluates (a training run, `evaluate`, `robustness`) would pay it."""
    n = x.shape[-1]
    weights = np.zeros(n)
    weights[0] = 1.0
    if n % 2 == 0:
        weights[n // 2] = 1.0
        weights[1:n // 2] = 2.0
    else:
        weights[1:(n + 1) // 2] = 2.0
    return np.fft.ifft(np.fft.fft(x, axis=-1) * weights, axis=-1)


def instantaneous_phase(angle: np.ndarray) -> np.ndarray:
    """The angle's phase (rad) at every step: the argument of the analytic signal of the angle minus its mean."""
    angle = np.asarray(angle, dtype=np.float64)
    return np.angle(analytic_signal(angle - angle.mean()))


def phase_difference(angle_a: np.ndarray, angle_b: np.ndarray) -> np.ndarray:
    """Per step, a's instantaneous phase minus b's, wrapped to [0, 2 pi)."""
    return np.mod(instantaneous_phase(angle_a) - instantaneous_phase(angle_b), 2 * np.pi)


def circular_mean(phases: np.ndarray) -> tuple[float, float]:
    """(circular mean in [0, 2 pi), mean resultant length in [0, 1]) of angles in rad."""
    vector = np.mean(np.exp(1j * np.asarray(phases, dtype=np.float64)))
    return float(np.mod(np.angle(vector), 2 * np.pi)), float(np.abs(vector))


def hip_crossings(hip_a: np.ndarray, hip_b: np.ndarray, band: float = CROSSING_BAND) -> int:
    """Times `hip_a - hip_b` goes from below -band to above +band or back (the hips passing each other)."""
    difference = np.asarray(hip_a, dtype=np.float64) - np.asarray(hip_b, dtype=np.float64)
    side = np.where(difference > band, 1, np.where(difference < -band, -1, 0))
    side = side[side != 0]
    return int(np.count_nonzero(np.diff(side)))


def symmetry_index(value_0: float, value_1: float) -> float:
    """|x_0 - x_1| / (|x_0| + |x_1|): 0 when both legs agree, 1 when one leg's value is 0; 0 when both are 0."""
    total = abs(value_0) + abs(value_1)
    return 0.0 if total == 0 else float(abs(value_0 - value_1) / total)


def episode_gait(joint_angles: np.ndarray, contacts: np.ndarray, fps: float = FPS,
                 transient_fraction: float = TRANSIENT_FRACTION) -> dict:
    """The gait measures of one episode (module docstring) from its per-step joint angles `(T, 4)`, `AGENTS`
    order, and leg contacts `(T, 2)`. The phase difference and resultant are None when the steady part has fewer
    than `MIN_PHASE_STEPS` steps."""
    joint_angles, contacts = np.asarray(joint_angles), np.asarray(contacts)
    if joint_angles.ndim != 2 or joint_angles.shape[1] != len(AGENTS):
        raise ValueError(f"joint_angles must have shape (T, {len(AGENTS)}), got {joint_angles.shape}")
    if contacts.shape != (len(joint_angles), len(LEGS)):
        raise ValueError(f"contacts must have shape ({len(joint_angles)}, {len(LEGS)}), got {contacts.shape}")
    if len(joint_angles) == 0:
        raise ValueError("an episode of 0 steps has no gait")
    steady = steady_part(len(joint_angles), transient_fraction)
    angles, contact = joint_angles[steady], contacts[steady]
    lower, upper = joint_limits()
    joints = {agent: {"swing_amplitude": swing_amplitude(angles[:, k]),
                      "time_at_limit": time_at_limit(angles[:, k], lower[k], upper[k])}
              for k, agent in enumerate(AGENTS)}
    legs = {leg: {"duty_factor": duty_factor(contact[:, i]), "touch_downs": int(len(touch_downs(contact[:, i]))),
                  "stepping_frequency_hz": stepping_frequency(contact[:, i], fps)} for i, leg in enumerate(LEGS)}
    if len(angles) >= MIN_PHASE_STEPS:
        phase, resultant = circular_mean(phase_difference(angles[:, HIPS[0]], angles[:, HIPS[1]]))
    else:
        phase, resultant = None, None
    crossings_hz = hip_crossings(angles[:, HIPS[0]], angles[:, HIPS[1]]) * fps / len(angles) if len(angles) else 0.0
    offset = float(np.mean(angles[:, HIPS[0]] - angles[:, HIPS[1]])) if len(angles) else 0.0
    return {"steady_from_step": steady.start, "steady_steps": len(angles), "joints": joints, "legs": legs,
            "hip_phase_difference": phase, "hip_phase_resultant": resultant, "hip_crossings_hz": crossings_hz,
            "hip_offset": offset, "symmetry_index": _symmetry(joints, legs)}


def _symmetry(joints: dict, legs: dict) -> dict[str, float]:
    pairs = {"hip_swing": [joints[AGENTS[k]]["swing_amplitude"] for k in HIPS],
             "knee_swing": [joints[AGENTS[k]]["swing_amplitude"] for k in KNEES],
             "duty_factor": [legs[leg]["duty_factor"] for leg in LEGS]}
    index = {name: symmetry_index(*values) for name, values in pairs.items()}
    index["mean"] = float(np.mean(list(index.values())))
    return index


def summarise_gait(per_episode: list[dict]) -> dict:
    """Over episodes: each measure's mean, the circular mean of the hip phase differences (None if no episode has
    one) and the mean of their resultants; plus the `is_alternating` verdict and its criteria."""
    if not per_episode:
        raise ValueError("no episodes to summarise")

    def mean(values):
        return float(np.mean(values))

    summary = {
        "steady_steps": mean([g["steady_steps"] for g in per_episode]),
        "joints": {agent: {m: mean([g["joints"][agent][m] for g in per_episode])
                           for m in ("swing_amplitude", "time_at_limit")} for agent in AGENTS},
        "legs": {leg: {m: mean([g["legs"][leg][m] for g in per_episode])
                       for m in ("duty_factor", "touch_downs", "stepping_frequency_hz")} for leg in LEGS},
        "symmetry_index": {name: mean([g["symmetry_index"][name] for g in per_episode])
                           for name in per_episode[0]["symmetry_index"]},
        "hip_crossings_hz": mean([g.get("hip_crossings_hz", math.nan) for g in per_episode]),
        "hip_offset": mean([g.get("hip_offset", math.nan) for g in per_episode]),
    }
    phased = [g for g in per_episode if g["hip_phase_difference"] is not None]
    summary["hip_phase_difference"] = circular_mean([g["hip_phase_difference"] for g in phased])[0] if phased else None
    summary["hip_phase_resultant"] = mean([g["hip_phase_resultant"] for g in phased]) if phased else None
    summary.update(is_alternating(summary))
    summary["alternating_episodes"] = sum(is_alternating(g)["alternating"] for g in per_episode)
    return summary


def is_alternating(gait: dict) -> dict:
    """Issue 21's alternating gait, checked on one episode's or a summary's measures (`alternating_criteria`).
    Returns `{"alternating": bool, "alternating_criteria": {name: {"value", "threshold", "passed"}}}`."""
    phase, resultant = gait["hip_phase_difference"], gait["hip_phase_resultant"]
    criteria = alternating_criteria(
        min(gait["joints"][AGENTS[k]]["swing_amplitude"] for k in HIPS), phase, resultant,
        max(gait["joints"][a]["time_at_limit"] for a in AGENTS), gait.get("hip_crossings_hz", math.nan))
    return {"alternating": all(c["passed"] for c in criteria.values()), "alternating_criteria": criteria}


def alternating_criteria(min_hip_swing: float, phase: float | None, resultant: float | None, at_limit: float,
                         crossings_hz: float) -> dict:
    """The criteria: both hips swing >= 0.5 rad, the hip-hip phase difference is within pi +- pi/4 with a
    resultant >= 0.6, no joint is within 0.05 rad of a limit for more than 20% of the steps, and the legs pass
    each other at least `MIN_HIP_CROSSINGS_HZ` times per second (anti-phase swings with one leg always in front
    are not a walk). A missing (None or NaN) measure fails its criterion."""
    if phase is not None and math.isnan(phase):
        phase = None
    if resultant is not None and math.isnan(resultant):
        resultant = None
    distance = None if phase is None else abs(math.remainder(phase - PHASE_TARGET, 2 * math.pi))
    return {
        "min_hip_swing_amplitude": {"value": min_hip_swing, "threshold": f">= {MIN_HIP_SWING}",
                                    "passed": min_hip_swing >= MIN_HIP_SWING},
        "hip_phase_distance_from_pi": {"value": distance, "threshold": f"<= pi/4 ({PHASE_TOLERANCE:.4f})",
                                       "passed": distance is not None and distance <= PHASE_TOLERANCE},
        "hip_phase_resultant": {"value": resultant, "threshold": f">= {MIN_PHASE_RESULTANT}",
                                "passed": resultant is not None and resultant >= MIN_PHASE_RESULTANT},
        "max_time_at_limit": {"value": at_limit, "threshold": f"<= {MAX_TIME_AT_LIMIT}",
                              "passed": at_limit <= MAX_TIME_AT_LIMIT},
        "hip_crossings_hz": {"value": crossings_hz, "threshold": f">= {MIN_HIP_CROSSINGS_HZ}",
                             "passed": crossings_hz >= MIN_HIP_CROSSINGS_HZ},  # NaN (older summaries) fails
    }


def alternating_of_flat(row) -> bool:
    """The verdict from one flat row's columns (`flat_gait`: swings, phase, R, at_limit.max, hip_cross_hz), so
    tables cached before a change of the criteria are judged by the current ones."""
    criteria = alternating_criteria(min(row["swing.hip_0"], row["swing.hip_1"]), row["hip_phase"],
                                    row["hip_phase_R"], row["at_limit.max"], row.get("hip_cross_hz", math.nan))
    return all(c["passed"] for c in criteria.values())


GAIT_CRITERIA_VERSION = 2  # 2: the hips must pass each other; caches of per-episode verdicts carry it


def flat_gait(gait: dict) -> dict[str, float]:
    """The measures as one flat row (`swing.hip_0`, `at_limit.hip_0`, `at_limit.max`, `duty.leg_0`, `hz.leg_0`,
    `touch_downs.leg_0`, `hip_phase`, `hip_phase_R`, `symmetry`, `alternating` as 1.0 / 0.0), for tables; NaN
    for a missing phase."""
    row = {}
    for agent, measures in gait["joints"].items():
        row[f"swing.{agent}"] = measures["swing_amplitude"]
        row[f"at_limit.{agent}"] = measures["time_at_limit"]
    row["at_limit.max"] = max(measures["time_at_limit"] for measures in gait["joints"].values())
    for leg, measures in gait["legs"].items():
        row[f"duty.{leg}"] = measures["duty_factor"]
        row[f"hz.{leg}"] = measures["stepping_frequency_hz"]
        row[f"touch_downs.{leg}"] = measures["touch_downs"]
    row["hip_phase"] = math.nan if gait["hip_phase_difference"] is None else gait["hip_phase_difference"]
    row["hip_phase_R"] = math.nan if gait["hip_phase_resultant"] is None else gait["hip_phase_resultant"]
    row["symmetry"] = gait["symmetry_index"]["mean"]
    row["hip_cross_hz"] = gait.get("hip_crossings_hz", math.nan)
    row["hip_offset"] = gait.get("hip_offset", math.nan)
    row["alternating"] = float(is_alternating(gait)["alternating"])
    return row


def hip_phase_series(joint_angles: np.ndarray, transient_fraction: float = TRANSIENT_FRACTION
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(steps, hip_0 minus hip_1 phase difference in [0, 2 pi)) over the steady part, for the figure."""
    steady = steady_part(len(joint_angles), transient_fraction)
    angles = np.asarray(joint_angles)[steady]
    return np.arange(steady.start, len(joint_angles)), phase_difference(angles[:, HIPS[0]], angles[:, HIPS[1]])

