"""Reference gait: format, loader, phase alignment, converters, default gait."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envs.joint_walker import (
    ReferenceGait,
    convert_seed_reference,
    default_reference_gait,
    load_reference_gait,
    procedural_gait,
)
from envs.joint_walker import reference as ref_mod
from envs.joint_walker.reference import estimate_cycle_length, gait_from_trajectory

SHARED_REFERENCE = Path(__file__).resolve().parents[2] / ".." / "shared" / "reference"
SEED_STATES = SHARED_REFERENCE / "BW_ref_states2.npy"
SEED_ACTIONS = SHARED_REFERENCE / "BW_ref_actions2.npy"


def _gait(cycle=6, seed=0):
    rng = np.random.default_rng(seed)
    return ReferenceGait(
        joint_angles=rng.uniform(-0.5, 0.9, (cycle, 4)),
        joint_speeds=rng.uniform(-1, 1, (cycle, 4)),
        hull_velocity=rng.uniform(0, 0.5, (cycle, 2)),
        actions=rng.uniform(-1, 1, (cycle, 4)),
        mean_forward_speed=0.25,
        cycle_length=cycle,
        source="unit test",
    )


def _require_seed_arrays():
    if not (SEED_STATES.is_file() and SEED_ACTIONS.is_file()):
        pytest.skip(f"seed reference arrays not found in {SHARED_REFERENCE.resolve()} (third-party data, not in the repo)")


def test_phase_index_is_step_modulo_cycle():
    gait = _gait(cycle=6)
    assert [gait.phase_index(t) for t in range(14)] == [0, 1, 2, 3, 4, 5, 0, 1, 2, 3, 4, 5, 0, 1]
    assert gait.phase(9) == pytest.approx(0.5)
    assert 0.0 <= gait.phase(5) < 1.0
    np.testing.assert_array_equal(gait.phase_index(np.array([0, 6, 13])), [0, 0, 1])


def test_save_load_roundtrip(tmp_path):
    gait = _gait()
    path = gait.save(tmp_path / "sub" / "gait.npz")
    loaded = load_reference_gait(path)
    for name in ("joint_angles", "joint_speeds", "hull_velocity", "actions"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(gait, name))
        assert getattr(loaded, name).dtype == np.float32
    assert loaded.cycle_length == 6
    assert loaded.mean_forward_speed == gait.mean_forward_speed
    assert loaded.source == "unit test"
    assert [p.name for p in path.parent.iterdir()] == ["gait.npz"]  # no temporary left behind
    with np.load(path, allow_pickle=False) as data:  # plain arrays, no pickles
        assert set(data.files) >= {"format", "joint_angles", "cycle_length", "mean_forward_speed"}


def test_save_is_atomic(tmp_path, monkeypatch):
    path = _gait(seed=1).save(tmp_path / "gait.npz")
    before = path.read_bytes()

    def broken_savez(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(ref_mod.np, "savez", broken_savez)
    with pytest.raises(OSError, match="disk full"):
        _gait(seed=2).save(path)
    assert path.read_bytes() == before  # the old file is intact
    assert [p.name for p in tmp_path.iterdir()] == ["gait.npz"]


def test_load_rejects_other_npz(tmp_path):
    np.savez(tmp_path / "x.npz", joint_angles=np.zeros((3, 4)))
    with pytest.raises(ValueError, match="not a reference gait"):
        load_reference_gait(tmp_path / "x.npz")


def test_validation():
    good = _gait()
    with pytest.raises(ValueError, match="shape"):
        ReferenceGait(good.joint_angles[:5], good.joint_speeds, good.hull_velocity, good.actions, 0.2, 6)
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        ReferenceGait(good.joint_angles, good.joint_speeds, good.hull_velocity, good.actions * 3, 0.2, 6)
    with pytest.raises(ValueError, match="non-finite"):
        bad = good.joint_speeds.copy()
        bad[0, 0] = np.nan
        ReferenceGait(good.joint_angles, bad, good.hull_velocity, good.actions, 0.2, 6)
    with pytest.raises(ValueError):  # the arrays are private, read-only copies
        good.joint_angles[0, 0] = 1.0


def test_estimate_cycle_length_finds_the_fundamental():
    rng = np.random.default_rng(0)
    t = np.arange(600)
    angles = np.stack(
        [np.sin(2 * np.pi * t / 37), np.sin(2 * np.pi * t / 37 + 1.0), 0.5 * np.sin(4 * np.pi * t / 37), np.cos(2 * np.pi * t / 37)],
        axis=1,
    )
    assert estimate_cycle_length(angles + 0.05 * rng.normal(size=angles.shape)) == 37
    with pytest.raises(ValueError):
        estimate_cycle_length(np.ones((100, 4)))


def test_gait_from_trajectory_cuts_the_best_wrapping_cycle():
    t = np.arange(301)
    states = np.zeros((301, 24), np.float32)
    states[:, [4, 6, 9, 11]] = np.sin(2 * np.pi * t / 20)[:, None] * [1.0, 0.5, -1.0, -0.5]
    states[:, [5, 7, 10, 12]] = np.cos(2 * np.pi * t / 20)[:, None]
    states[:, 2] = 0.3 + 0.01 * np.sin(2 * np.pi * t / 20)
    states[:150, 4] += np.linspace(1.0, 0.1, 150)  # start-up transient: the cycle must come after it
    actions = np.tile(np.linspace(-3, 3, 4), (300, 1))
    gait = gait_from_trajectory(states, actions, skip=20, source="synthetic")
    assert gait.cycle_length == 20
    start = int(gait.source.split("steps ")[1].split("..")[0])
    assert start >= 150
    np.testing.assert_array_equal(gait.joint_angles, states[start : start + 20, [4, 6, 9, 11]])
    np.testing.assert_array_equal(gait.actions[0], [-1, -1, 1, 1])  # clipped
    assert gait.mean_forward_speed == pytest.approx(0.3, abs=1e-6)


def test_convert_seed_reference():
    _require_seed_arrays()
    states = np.load(SEED_STATES)
    actions = np.load(SEED_ACTIONS)
    gait = convert_seed_reference(SEED_STATES, SEED_ACTIONS)
    # The seed gait steps with hip_1 about every 16 steps (shared/reference/README.md).
    assert 12 <= gait.cycle_length <= 20
    start = int(gait.source.split("steps ")[1].split("..")[0])
    assert start >= 100
    rows = slice(start, start + gait.cycle_length)
    np.testing.assert_array_equal(gait.joint_angles, states[rows][:, [4, 6, 9, 11]])
    np.testing.assert_array_equal(gait.joint_speeds, states[rows][:, [5, 7, 10, 12]])
    np.testing.assert_array_equal(gait.hull_velocity, states[rows][:, 2:4])
    np.testing.assert_array_equal(gait.actions, np.clip(actions[rows], -1, 1))
    assert 0.3 < gait.mean_forward_speed < 0.7

    whole = convert_seed_reference(SEED_STATES, SEED_ACTIONS, whole_episode=True)
    assert whole.cycle_length == 500
    np.testing.assert_array_equal(whole.joint_angles, states[:500][:, [4, 6, 9, 11]])
    assert whole.mean_forward_speed == pytest.approx(float(states[:500, 2].mean()), rel=1e-6)


def test_procedural_gait_is_a_walking_cycle():
    gait = procedural_gait()
    assert 40 <= gait.cycle_length <= 90  # one stride of each leg (63 steps with gymnasium 1.x)
    assert gait.mean_forward_speed > 0.2  # it walks forward
    assert np.all(np.abs(gait.actions) <= 1)
    # Both hips swing (an alternating gait): each covers most of its range.
    hip_range = np.ptp(gait.joint_angles[:, [0, 2]], axis=0)
    assert np.all(hip_range > 0.8)
    # The cycle wraps around smoothly compared with its own spread.
    jump = np.abs(gait.joint_angles[0] - gait.joint_angles[-1])
    assert np.all(jump < 0.3 * np.ptp(gait.joint_angles, axis=0))


def test_default_gait_prefers_the_shipped_file(tmp_path, monkeypatch):
    shipped = _gait(cycle=9).save(tmp_path / "reference_gait.npz")
    monkeypatch.setattr(ref_mod, "SHIPPED_GAIT_PATH", shipped)
    default_reference_gait.cache_clear()
    try:
        assert default_reference_gait().cycle_length == 9
        monkeypatch.setattr(ref_mod, "SHIPPED_GAIT_PATH", tmp_path / "missing.npz")
        default_reference_gait.cache_clear()
        assert default_reference_gait().source.startswith("procedural")
    finally:
        default_reference_gait.cache_clear()


def test_record_gait_refuses_a_fall():
    with pytest.raises(RuntimeError, match="fell"):
        ref_mod.record_gait(lambda obs: np.array([1.0, -1.0, 1.0, -1.0]), steps=300, skip=0)


def _hip_gait(gait, cycles: int = 4):
    """(phase difference, resultant, hip swings, hip crossings per cycle) of a gait's cycle repeated `cycles` times."""
    from decentral.evaluation import gait as measures

    angles = np.tile(gait.joint_angles, (cycles, 1))
    phase, resultant = measures.circular_mean(measures.phase_difference(angles[:, 0], angles[:, 2]))
    swings = [measures.swing_amplitude(angles[:, j]) for j in (0, 2)]
    return phase, resultant, swings, measures.hip_crossings(angles[:, 0], angles[:, 2]) / cycles


def test_the_shipped_alternating_gait_alternates_and_the_default_one_limps():
    from decentral.config import load_config
    from decentral.assembly.parts import load_reference

    alternating = load_reference(load_config(None, ["env.reference=alternating"]))
    assert alternating.cycle_length == 63 and alternating.mean_forward_speed > 0.4
    phase, resultant, swings, crossings = _hip_gait(alternating)
    assert abs(phase - np.pi) <= np.pi / 4 and resultant >= 0.6  # issue 21's criteria, on the reference itself
    assert min(swings) >= 0.5 and crossings >= 1  # both hips swing and pass each other once or more per cycle
    _, resultant, _, crossings = _hip_gait(default_reference_gait())
    assert resultant < 0.6 and crossings == 0  # the default reference's legs never pass each other


def test_parallel_env_accepts_the_named_gaits_the_config_accepts():
    from envs.joint_walker import JointWalkerVecEnv, parallel_env
    from envs.joint_walker.reference import NAMED_GAITS

    for name, gait in NAMED_GAITS.items():
        env = parallel_env(reference=name)
        assert env.reference.cycle_length == gait().cycle_length
        env.close()
        JointWalkerVecEnv(1, reference=name).close()
