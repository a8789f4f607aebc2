"""The gait terms of the reward (`envs.joint_walker.gait_terms`): known answers, both env paths alike, off = unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from envs.joint_walker import AGENTS, JointWalkerVecEnv, RewardWeights, parallel_env
from envs.joint_walker.gait_terms import (OFFSET_STEPS, STRIDE_SPEED, HipCrossingTracker, HipOffsetTracker,
                                          HipStrideTracker, at_limit, footfall, in_flight, joint_limits)
from envs.joint_walker.spec import HULL_VX, JOINT_ANGLE, LEG_CONTACT

GAIT = RewardWeights(native=1.0, limit=0.3, alternation=2.0, offset=0.5, stride=0.7, flight=0.4, footfall=0.6,
                     hip_tracking=0.8)


def hip_rows(differences):
    obs = np.zeros((len(differences), 24), dtype=np.float32)
    obs[:, JOINT_ANGLE[0]] = np.asarray(differences) / 2
    obs[:, JOINT_ANGLE[2]] = -np.asarray(differences) / 2
    return obs


def test_a_crossing_is_counted_once_each_time_the_hips_pass_each_other():
    # hip_0 - hip_1: starts behind, jitters inside the band (nothing), passes to the front (1), stays, passes
    # back (1), enters the band and returns to the same side (nothing).
    differences = [-0.5, -0.1, 0.1, -0.1, 0.4, 0.6, 0.3, -0.3, -0.1, -0.4]
    tracker = HipCrossingTracker(1)
    tracker.reset(hip_rows(differences[:1]))
    bonuses = [tracker.step(hip_rows([d]))[0] for d in differences[1:]]
    assert bonuses == [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0]


def test_crossings_restart_with_each_episode():
    tracker = HipCrossingTracker(2)
    tracker.reset(hip_rows([-0.5, -0.5]))
    tracker.reset(hip_rows([0.0, 0.0]), envs=np.array([True, False]))  # env 0 starts a new episode in the band
    assert tracker.step(hip_rows([0.5, 0.5])).tolist() == [0.0, 1.0]  # env 0 had no side yet


def test_the_offset_is_the_gap_of_a_front_leg_that_stays_in_front_and_small_for_alternating_legs():
    steps = np.arange(300)
    front = 0.6 + 0.3 * np.sin(2 * np.pi * steps / 30)  # both hips swing, hip_0 always 0.6 rad ahead on average
    alternating = 0.6 * np.sin(2 * np.pi * steps / 30)  # the hips pass each other twice a stride
    tracker = HipOffsetTracker(2)
    tracker.reset(hip_rows([front[0], alternating[0]]))
    offsets = np.array([tracker.step(hip_rows([f, a])) for f, a in zip(front[1:], alternating[1:])])
    steady = offsets[3 * OFFSET_STEPS:]
    assert steady[:, 0] == pytest.approx(0.6, abs=0.1) and (steady[:, 1] < 0.1).all()
    assert steady[:, 0].min() > 5 * steady[:, 1].max()
    tracker.reset(hip_rows([0.0, 0.0]), envs=np.array([True, False]))  # env 0 starts a new episode
    assert tracker.mean[0] == 0.0 and tracker.mean[1] != 0.0


def test_the_stride_pays_legs_that_take_turns_in_front_while_moving_forward():
    steps = np.arange(400)
    swing = 0.6 * np.sin(2 * np.pi * steps / 30)  # hip_0 - hip_1: each leg 0.6 rad in front in turn
    signals = {  # name: (hip_0 - hip_1, forward speed in observation units)
        "alternating": (swing, 2 * STRIDE_SPEED),  # full speed factor (capped at 1)
        "slow": (swing, STRIDE_SPEED / 2),  # the same legs at half the speed that earns it all
        "in place": (swing, 0.0),  # scissoring without moving forward
        "front leg in front": (0.6 + 0.3 * np.sin(2 * np.pi * steps / 30), 2 * STRIDE_SPEED),
        "in phase": (0.0 * swing, 2 * STRIDE_SPEED),
    }
    rows = []
    for differences, speed in signals.values():
        obs = hip_rows(differences)
        obs[:, HULL_VX] = speed
        rows.append(obs)
    tracker = HipStrideTracker(len(signals))
    tracker.reset(np.stack([r[0] for r in rows]))
    strides = np.array([tracker.step(np.stack([r[t] for r in rows])) for t in steps[1:]])
    steady = dict(zip(signals, strides[3 * OFFSET_STEPS:].T))
    # Each leg's mean lead over the other for a sine of amplitude 0.6 rad is 0.6 / pi; the minimum of the two
    # averages, each rippling with the stride, sits a little below it.
    assert 0.8 * 0.6 / np.pi < steady["alternating"].mean() <= 0.6 / np.pi
    assert steady["slow"] == pytest.approx(steady["alternating"] / 2)
    assert (steady["in place"] == 0).all() and (steady["in phase"] == 0).all()
    assert steady["front leg in front"].max() < 0.01 < steady["alternating"].min()
    tracker.reset(np.stack([r[0] for r in rows]), envs=np.arange(len(signals)) == 0)  # env 0: a new episode
    assert tracker.leads[0].tolist() == [0.0, 0.0] and tracker.leads[1].min() > 0


def test_in_flight_only_with_both_feet_off_the_ground():
    obs = np.zeros((4, 24), dtype=np.float32)
    obs[1, LEG_CONTACT[0]] = 1.0  # leg 0 down
    obs[2, LEG_CONTACT[1]] = 1.0  # leg 1 down
    obs[3, list(LEG_CONTACT)] = 1.0  # both down
    assert in_flight(obs).tolist() == [1.0, 0.0, 0.0, 0.0]


def test_footfall_pays_the_foot_the_clock_asks_for_while_moving_forward():
    # Rows: leg 0 alone down, leg 1 alone down, both down, neither; at phase 0.25 (leg 0's half, sin = 1), 0.75
    # (leg 1's half, sin = -1) and 0.5 (the switch, sin = 0); forward at STRIDE_SPEED or faster.
    contacts = np.array([[1, 0], [0, 1], [1, 1], [0, 0]], dtype=np.float32)
    obs = np.zeros((4, 24), dtype=np.float32)
    obs[:, list(LEG_CONTACT)] = contacts
    obs[:, HULL_VX] = 2 * STRIDE_SPEED
    for phase, expected in [(0.25, [1, -1, 0, 0]), (0.75, [-1, 1, 0, 0]), (0.5, [0, 0, 0, 0])]:
        np.testing.assert_allclose(footfall(obs, np.full(4, phase)), expected, atol=1e-12)
    obs[:, HULL_VX] = STRIDE_SPEED / 4  # slow: a quarter of it; standing or going back: nothing
    np.testing.assert_allclose(footfall(obs, np.full(4, 0.25)), [0.25, -0.25, 0, 0])
    obs[:, HULL_VX] = -0.1
    assert (footfall(obs, np.full(4, 0.25)) == 0).all()


def test_at_limit_uses_the_walkers_limits():
    lower, upper = joint_limits()
    assert lower.tolist() == pytest.approx([-0.8, -0.6, -0.8, -0.6]) and upper.tolist() == pytest.approx([1.1, 0.9, 1.1, 0.9])
    angles = np.array([[upper[0] - 0.01, 0.0, lower[2] + 0.049, lower[3] + 0.06]])
    assert at_limit(angles).tolist() == [[1.0, 0.0, 1.0, 0.0]]


def _run(weights, steps=250, num_envs=3, seed=5):
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, num_envs, 4)).astype(np.float32)
    vec = JointWalkerVecEnv(num_envs, seed=seed, max_cycles=120, reward_weights=weights)
    pars = [parallel_env(max_cycles=120, reward_weights=weights) for _ in range(num_envs)]
    vec.reset()
    for j, p in enumerate(pars):
        p.reset(seed=seed + j)
    vec_rewards, par_rewards, par_infos = [], [], []
    for action in actions:
        _, _, rewards, _, _, infos = vec.step(action)
        vec_rewards.append(rewards)
        step_rewards, step_infos = [], []
        for j, p in enumerate(pars):
            _, rew, term, trunc, info = p.step({a: action[j, i : i + 1] for i, a in enumerate(AGENTS)})
            step_rewards.append([rew[a] for a in AGENTS])
            step_infos.append(info)
            if term["hip_0"] or trunc["hip_0"]:
                p.reset()
        par_rewards.append(step_rewards)
        par_infos.append(step_infos)
    vec.close()
    return np.array(vec_rewards), np.array(par_rewards), par_infos


def test_both_env_paths_give_the_same_gait_rewards():
    vec, par, infos = _run(GAIT)
    np.testing.assert_allclose(vec, par, rtol=1e-6, atol=1e-5)
    native = np.array([[[info[a]["reward_native"] for a in AGENTS] for info in step] for step in infos])
    limit = np.array([[[info[a]["reward_at_limit"] for a in AGENTS] for info in step] for step in infos])
    alternation = np.array([[info["hip_0"]["reward_alternation"] for info in step] for step in infos])
    offset = np.array([[info["hip_0"]["reward_offset"] for info in step] for step in infos])
    stride = np.array([[info["hip_0"]["reward_stride"] for info in step] for step in infos])
    flight = np.array([[info["hip_0"]["reward_flight"] for info in step] for step in infos])
    footfalls = np.array([[info["hip_0"]["reward_footfall"] for info in step] for step in infos])
    tracking = np.array([[info["hip_0"]["reward_hip_tracking"] for info in step] for step in infos])
    expected = native - 0.3 * limit + (2.0 * alternation - 0.5 * offset + 0.7 * stride - 0.4 * flight
                                       + 0.6 * footfalls + 0.8 * tracking)[..., None]
    np.testing.assert_allclose(par, expected, rtol=1e-9, atol=1e-9)
    assert limit.sum() > 0 and alternation.sum() > 0  # random torques hit the limits and alternate sometimes
    assert (offset > 0).all() and stride.sum() > 0 and 0 < flight.sum() < flight.size
    assert (footfalls != 0).any() and 0 < tracking.min() < tracking.max() <= 1


def test_gait_terms_off_leave_the_rewards_as_they_were():
    vec_off, par_off, infos = _run(RewardWeights(native=1.0))
    native = np.array([[[info[a]["reward_native"] for a in AGENTS] for info in step] for step in infos])
    np.testing.assert_array_equal(par_off, native)
    assert "reward_at_limit" not in infos[0][0]["hip_0"]
    np.testing.assert_array_equal(vec_off, native.astype(np.float32))


def test_hip_tracking_pays_the_reference_hip_difference_with_a_narrow_kernel():
    from envs.joint_walker.gait_terms import HIP_TRACKING_WIDTH, hip_tracking
    from envs.joint_walker.spec import JOINT_ANGLE

    obs = np.zeros((4, 24))
    obs[:, JOINT_ANGLE[0]] = [0.3, 0.45, 1.0, -0.3]
    obs[:, JOINT_ANGLE[2]] = [-0.3, -0.3, 0.3, 0.3]  # hip differences 0.6, 0.75, 0.7, -0.6
    reward = hip_tracking(obs, np.full(4, 0.6))
    np.testing.assert_allclose(reward[:2], [1.0, np.exp(-1.0)])  # on the reference; one width off
    assert HIP_TRACKING_WIDTH == pytest.approx(0.15)
    assert reward[2] == pytest.approx(np.exp(-(0.1 / 0.15) ** 2)) and reward[3] < 1e-20  # the mirror image earns 0
    # A front leg 0.7 rad ahead of an alternating reference (d_ref ~ 0) earns nothing, where eq. 1's pose term
    # still paid exp(2 cos 0.7 - 2) = 0.63 per hip.
    ahead = np.zeros((1, 24))
    ahead[0, JOINT_ANGLE[0]] = 0.7
    assert hip_tracking(ahead, np.zeros(1))[0] < 1e-9
