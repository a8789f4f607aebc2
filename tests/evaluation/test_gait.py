"""Gait measures on synthetic signals with known answers, and in `decentral evaluate` of the shipped controller."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import run_cli

from decentral.evaluation import gait
from envs.joint_walker.spec import AGENTS

FPS = 50
STEPS = 1000


def _sine(period_steps: float, phase: float = 0.0, amplitude: float = 0.4, offset: float = 0.2) -> np.ndarray:
    return offset + amplitude * np.sin(2 * np.pi * np.arange(STEPS) / period_steps + phase)


def _square_contact(period: int, on_steps: int, start: int = 3) -> np.ndarray:
    """On for `on_steps` of every `period` steps, the first stance starting at `start` (a touch-down)."""
    return (((np.arange(STEPS) - start) % period) < on_steps).astype(float)


def _angles(hip_0, hip_1, knee_0=None, knee_1=None) -> np.ndarray:
    knee = _sine(40, amplitude=0.3, offset=0.1)
    columns = {"hip_0": hip_0, "hip_1": hip_1, "knee_0": knee if knee_0 is None else knee_0,
               "knee_1": knee if knee_1 is None else knee_1}
    return np.stack([columns[a] for a in AGENTS], axis=1)


def test_the_joint_limits_are_the_walkers_in_observation_terms():
    lower, upper = gait.joint_limits()
    # BipedalWalker's hips: -0.8..1.1 rad; knees -1.6..-0.1 rad, observed with +1.
    assert lower == pytest.approx([-0.8, -0.6, -0.8, -0.6], abs=1e-5)
    assert upper == pytest.approx([1.1, 0.9, 1.1, 0.9], abs=1e-5)


def test_sines_in_anti_phase_differ_by_pi_with_resultant_one():
    difference = gait.phase_difference(_sine(40), _sine(40, phase=np.pi))
    mean, resultant = gait.circular_mean(difference[100:-100])  # away from the transform's edges
    assert mean == pytest.approx(np.pi, abs=0.02)
    assert resultant > 0.99


def test_legs_passing_each_other_are_counted_and_one_leg_always_ahead_is_not():
    # Anti-phase hips of amplitude 0.4 around the same offset: the difference (amplitude 0.8) crosses the 0.25 rad
    # band twice per period of 40 steps, i.e. 2 * 50 / 40 = 2.5 times per second.
    walking = gait.episode_gait(_angles(_sine(40), _sine(40, phase=np.pi)), np.zeros((STEPS, 2)))
    assert walking["hip_crossings_hz"] == pytest.approx(2.5, abs=0.1)
    # The same anti-phase swing with hip_0 always 1 rad ahead (the limp of issue 21): no crossing at all.
    ahead = gait.episode_gait(_angles(_sine(40, offset=0.7), _sine(40, phase=np.pi, offset=-0.3)), np.zeros((STEPS, 2)))
    assert ahead["hip_crossings_hz"] == 0.0
    assert ahead["hip_phase_difference"] == pytest.approx(np.pi, abs=0.05)  # the phase alone cannot tell them apart
    assert gait.flat_gait(gait.summarise_gait([walking, ahead]))["hip_cross_hz"] == pytest.approx(1.25, abs=0.05)
    # hip_offset measures that gap: 1 rad ahead, against ~0 for hips swinging around the same angle.
    assert ahead["hip_offset"] == pytest.approx(1.0, abs=0.02) and abs(walking["hip_offset"]) < 0.02
    assert gait.flat_gait(gait.summarise_gait([walking, ahead]))["hip_offset"] == pytest.approx(0.5, abs=0.02)


@pytest.mark.parametrize("n", [1, 2, 17, 64, 301])
def test_the_analytic_signal_is_scipys_hilbert(n):
    from scipy.signal import hilbert

    x = np.random.default_rng(n).normal(size=n).cumsum()
    np.testing.assert_allclose(gait.analytic_signal(x), hilbert(x), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(gait.analytic_signal(x).real, x, atol=1e-12)  # the real part is the signal itself


def test_sines_in_phase_differ_by_zero():
    mean, resultant = gait.circular_mean(gait.phase_difference(_sine(40), _sine(40, amplitude=0.2, offset=-0.3)))
    assert abs(math.remainder(mean, 2 * np.pi)) < 0.02
    assert resultant > 0.99


def test_a_quarter_period_lead_is_half_pi():
    mean, _ = gait.circular_mean(gait.phase_difference(_sine(50, phase=np.pi / 2), _sine(50))[100:-100])
    assert mean == pytest.approx(np.pi / 2, abs=0.02)


def test_swing_amplitude_is_the_5_95_percentile_range():
    ramp = np.linspace(0.0, 1.0, 1001)
    assert gait.swing_amplitude(ramp) == pytest.approx(0.9)
    assert gait.swing_amplitude(_sine(40, amplitude=0.4)) == pytest.approx(0.8 * np.sin(0.45 * np.pi), abs=0.01)


def test_a_pinned_joint_is_at_its_limit_all_the_time():
    pinned = np.full(STEPS, 1.1) + np.random.default_rng(0).normal(0, 0.01, STEPS)
    assert gait.time_at_limit(pinned, -0.8, 1.1) == pytest.approx(1.0)
    assert gait.time_at_limit(_sine(40, amplitude=0.4, offset=0.2), -0.8, 1.1) == 0.0
    # Within the margin below the upper limit counts, just outside does not; beyond the limit counts.
    assert gait.time_at_limit(np.array([1.06, 1.04, 1.2, -0.76, -0.74]), -0.8, 1.1) == pytest.approx(3 / 5)


def test_a_square_contact_gives_its_duty_factor_frequency_and_touch_downs():
    period, on = 25, 15  # 0.5 s strides at 50 Hz, 60% of each on the ground
    contact = _square_contact(period, on)
    assert gait.duty_factor(contact) == pytest.approx(on / period, abs=0.005)
    assert gait.stepping_frequency(contact, FPS) == pytest.approx(FPS / period)
    assert len(gait.touch_downs(contact)) == len(range(3, STEPS, period))
    assert gait.stepping_frequency(np.ones(STEPS), FPS) == 0.0  # one leg that never lifts never steps
    assert len(gait.touch_downs(np.ones(STEPS))) == 0


def test_an_alternating_synthetic_gait_passes_and_a_limp_fails():
    contacts = np.stack([_square_contact(40, 24), _square_contact(40, 24, start=23)], axis=1)
    walking = gait.episode_gait(_angles(_sine(40, amplitude=0.4), _sine(40, phase=np.pi, amplitude=0.4)), contacts)
    assert walking["steady_from_step"] == int(STEPS * gait.TRANSIENT_FRACTION)
    assert walking["steady_steps"] == STEPS - walking["steady_from_step"]
    assert walking["hip_phase_difference"] == pytest.approx(np.pi, abs=0.05)
    assert walking["hip_phase_resultant"] > 0.95
    assert walking["symmetry_index"]["hip_swing"] == pytest.approx(0.0, abs=1e-9)
    assert walking["symmetry_index"]["duty_factor"] == pytest.approx(0.0, abs=0.01)
    assert walking["legs"]["leg_0"]["stepping_frequency_hz"] == pytest.approx(FPS / 40)
    verdict = gait.is_alternating(walking)
    assert verdict["alternating"], verdict

    # hip_1 held at its upper limit, only leg 0 steps (the shipped controller's limp).
    limp_contacts = np.stack([_square_contact(40, 24), np.ones(STEPS)], axis=1)
    limp = gait.episode_gait(_angles(_sine(40, amplitude=0.4), np.full(STEPS, 1.1)), limp_contacts)
    assert limp["joints"]["hip_1"]["time_at_limit"] == 1.0
    assert limp["symmetry_index"]["hip_swing"] == pytest.approx(1.0)
    criteria = gait.is_alternating(limp)
    assert not criteria["alternating"]
    assert not criteria["alternating_criteria"]["min_hip_swing_amplitude"]["passed"]
    assert not criteria["alternating_criteria"]["max_time_at_limit"]["passed"]

    # Anti-phase swings around a forward and a backward mean: the front leg stays in front (the gait-reward runs).
    front = gait.episode_gait(_angles(_sine(40, amplitude=0.4) + 0.5, _sine(40, phase=np.pi, amplitude=0.4) - 0.5),
                              contacts)
    criteria = gait.is_alternating(front)["alternating_criteria"]
    assert front["hip_crossings_hz"] == 0.0 and not criteria["hip_crossings_hz"]["passed"]
    assert [name for name, c in criteria.items() if not c["passed"]] == ["hip_crossings_hz"]
    assert walking["hip_crossings_hz"] == pytest.approx(2 * FPS / 40, rel=0.1)  # two crossings per stride

    for episode in (walking, limp, front):  # the verdict from a table's flat columns is the same
        assert gait.alternating_of_flat(gait.flat_gait(episode)) == gait.is_alternating(episode)["alternating"]

    summary = gait.summarise_gait([walking, limp])
    assert summary["alternating_episodes"] == 1
    assert summary["joints"]["hip_1"]["time_at_limit"] == pytest.approx(0.5)
    assert set(gait.flat_gait(summary)) >= {"swing.hip_0", "hip_phase", "hip_phase_R", "alternating"}


def test_the_summary_takes_the_circular_mean_of_the_phases():
    episode = gait.episode_gait(_angles(_sine(40), _sine(40, phase=np.pi)), np.ones((STEPS, 2)))
    near_zero = [dict(episode, hip_phase_difference=value) for value in (0.1, 2 * np.pi - 0.1)]
    assert abs(math.remainder(gait.summarise_gait(near_zero)["hip_phase_difference"], 2 * np.pi)) < 1e-9


def test_bad_signals_are_refused():
    with pytest.raises(ValueError, match="contacts must have shape"):
        gait.episode_gait(np.zeros((10, 4)), np.zeros((9, 2)))
    with pytest.raises(ValueError, match="joint_angles must have shape"):
        gait.episode_gait(np.zeros((10, 3)), np.zeros((10, 2)))
    short = gait.episode_gait(np.zeros((5, 4)), np.zeros((5, 2)))  # too short for a phase: None, not a number
    assert short["hip_phase_difference"] is None and not gait.is_alternating(short)["alternating"]


@pytest.mark.e2e
def test_evaluate_writes_the_gait_of_the_shipped_controller(tmp_path):
    out = tmp_path / "eval"
    result = run_cli("evaluate", "--pretrained", "default", "--episodes", "1", "--out", out)
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert {"gait", "gait_kind", "gait_per_episode"} <= set(summary)
    assert set(summary["gait"]["joints"]) == set(AGENTS) and set(summary["gait"]["legs"]) == {"leg_0", "leg_1"}
    assert isinstance(summary["gait"]["alternating"], bool)
    # The shipped controller limps: hip_1 held at its upper limit (issue 21).
    assert summary["gait"]["joints"]["hip_1"]["time_at_limit"] > 0.8 and not summary["gait"]["alternating"]
    assert (out / "gait_diagram.png").stat().st_size > 0 and (out / "hip_phase.png").stat().st_size > 0
    assert "hip-hip phase" in result.stdout
