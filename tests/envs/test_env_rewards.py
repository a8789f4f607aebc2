"""Reward terms against report eq. 1 and 2 on hand-computed cases, weights and schedules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker

from envs.joint_walker import AGENTS, JointWalkerVecEnv, RewardWeights, parallel_env
from envs.joint_walker import rewards as R
from envs.joint_walker.reference import ReferenceGait

JOINT_ANGLE = [4, 6, 9, 11]
JOINT_SPEED = [5, 7, 10, 12]


def _literal_pose(theta, ref):
    """Eq. 1's pose term for one joint, written as in the report."""
    return math.exp(-((math.cos(theta) - math.cos(ref)) ** 2 + (math.sin(theta) - math.sin(ref)) ** 2))


def test_goal_reward_is_eq2_with_linear_shortfall():
    # v_ref = 0.5, v_x = 0.3: shortfall 0.2 -> exp(-0.8) (the report's text).
    assert R.goal_reward(0.3, 0.5) == pytest.approx(math.exp(-0.8), rel=1e-12)
    assert R.goal_reward(0.3, 0.5) == pytest.approx(0.449329, abs=1e-6)
    # The seed's code squared the shortfall: exp(-4 * 0.04) = 0.852. Not what we implement.
    assert R.goal_reward(0.3, 0.5) != pytest.approx(math.exp(-4 * 0.2**2), abs=1e-3)
    # At or above the reference speed the reward saturates at 1.
    assert R.goal_reward(0.5, 0.5) == 1.0
    assert R.goal_reward(0.9, 0.5) == 1.0
    assert R.goal_reward(-0.1, 0.5) == pytest.approx(math.exp(-2.4))


def test_pose_reward_is_eq1_for_one_joint():
    # Hand-computed: th = 0.3, ref = 0.1: chord^2 = 2 - 2 cos(0.2) = 0.0398668 -> exp(-0.0398668).
    assert R.pose_reward(np.array(0.3), 0.1) == pytest.approx(0.960917, abs=1e-6)
    assert R.pose_reward(np.array(0.3), 0.1) == pytest.approx(_literal_pose(0.3, 0.1), rel=1e-12)
    assert R.pose_reward(np.array(1.2), 1.2) == 1.0
    # Opposite angles: chord^2 = 4.
    assert R.pose_reward(np.array(math.pi), 0.0) == pytest.approx(math.exp(-4.0))
    rng = np.random.default_rng(0)
    a, r = rng.uniform(-3, 3, 50), rng.uniform(-3, 3, 50)
    np.testing.assert_allclose(R.pose_reward(a, r), [_literal_pose(x, y) for x, y in zip(a, r)], rtol=1e-12)
    # Gym's +1 offset on knee angles, present in both walker and reference, cancels.
    np.testing.assert_allclose(R.pose_reward(a + 1.0, r + 1.0), R.pose_reward(a, r), rtol=1e-12)


def test_velocity_reward_is_eq1_for_one_joint():
    # (0.5 - 0.1)^2 = 0.16 -> exp(-1.5 * 0.16) = exp(-0.24).
    assert R.velocity_reward(np.array(0.5), 0.1) == pytest.approx(math.exp(-0.24), rel=1e-12)
    assert R.velocity_reward(np.array(-0.2), -0.2) == 1.0


def test_combine_weights_each_term():
    w = {
        "hip_0": RewardWeights(native=1.0, goal=0.0, imitation=0.0),
        "knee_0": RewardWeights(native=0.0, goal=1.0, imitation=0.0),
        "hip_1": RewardWeights(native=0.0, goal=0.0, imitation=1.0, pose=1.0, velocity=0.0),
        "knee_1": RewardWeights(native=0.5, goal=0.2, imitation=0.8, pose=0.7, velocity=0.3),
    }
    table = R.WeightTable(w)
    pose = np.array([0.9, 0.8, 0.7, 0.6])
    vel = np.array([0.5, 0.4, 0.3, 0.2])
    out = R.combine(table, np.float64(-2.0), np.float64(0.25), pose, vel)
    assert out.tolist() == pytest.approx([-2.0, 0.25, 0.7, 0.5 * -2.0 + 0.2 * 0.25 + 0.8 * (0.7 * 0.6 + 0.3 * 0.2)])


def test_scalar_path_equals_array_path():
    rng = np.random.default_rng(1)
    weights = {a: RewardWeights(*rng.uniform(-1, 1, 5)) for a in AGENTS}
    table = R.WeightTable(weights)
    for _ in range(20):
        obs = rng.uniform(-1, 1, 24).astype(np.float32)
        ra, rs = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
        native = float(rng.normal())
        totals, goal, pose, vel = R.step_rewards(table, obs.tolist(), native, ra.tolist(), rs.tolist(), 0.3)
        np.testing.assert_allclose(goal, R.goal_reward(obs[2], 0.3), rtol=1e-12)
        np.testing.assert_allclose(pose, R.pose_reward(obs[JOINT_ANGLE], ra), rtol=1e-12)
        np.testing.assert_allclose(vel, R.velocity_reward(obs[JOINT_SPEED], rs), rtol=1e-12)
        expected = R.combine(table, native, R.goal_reward(obs[2], 0.3), R.pose_reward(obs[JOINT_ANGLE], ra), R.velocity_reward(obs[JOINT_SPEED], rs))
        np.testing.assert_allclose(totals, expected, rtol=1e-12, atol=1e-12)


def test_reward_weights_validation_and_coercion():
    assert RewardWeights() == RewardWeights(native=1.0, goal=0.0, imitation=0.0, pose=0.7, velocity=0.3)
    assert RewardWeights.coerce({"goal": 0.2, "imitation": 0.8}) == RewardWeights(goal=0.2, imitation=0.8)
    with pytest.raises(ValueError, match="unknown"):
        RewardWeights.coerce({"gaol": 1.0})
    with pytest.raises(ValueError):
        RewardWeights(native=float("nan"))
    with pytest.raises(ValueError, match="unknown agent"):
        R.resolve_weights({"hip_2": RewardWeights()})
    both = R.resolve_weights({"knee_0": {"native": 0.0}})
    assert both["knee_0"].native == 0.0 and both["hip_0"] == RewardWeights()
    one = R.resolve_weights({"goal": 1.0})
    assert all(w == RewardWeights(goal=1.0) for w in one.values())


def _gait(cycle=5):
    rng = np.random.default_rng(3)
    return ReferenceGait(
        joint_angles=rng.uniform(-0.5, 0.9, (cycle, 4)),
        joint_speeds=rng.uniform(-1, 1, (cycle, 4)),
        hull_velocity=rng.uniform(0, 0.5, (cycle, 2)),
        actions=rng.uniform(-1, 1, (cycle, 4)),
        mean_forward_speed=0.4,
        cycle_length=cycle,
        source="test",
    )


def test_env_rewards_follow_the_equations_at_the_aligned_phase():
    gait = _gait(cycle=5)
    weights = {
        "hip_0": RewardWeights(native=0.5, goal=0.2, imitation=0.8, pose=0.7, velocity=0.3),
        "knee_0": RewardWeights(native=0.0, goal=1.0, imitation=0.0),
        "hip_1": RewardWeights(native=0.0, goal=0.0, imitation=1.0, pose=0.0, velocity=1.0),
        "knee_1": RewardWeights(native=1.0, goal=0.3, imitation=0.7, pose=0.5, velocity=0.5),
    }
    par = parallel_env(reference=gait, reward_weights=weights)
    raw = BipedalWalker()
    par.reset(seed=2)
    raw.reset(seed=2)
    rng = np.random.default_rng(0)
    for t in range(1, 13):
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        _, rewards, _, _, infos = par.step({a: action[i : i + 1] for i, a in enumerate(AGENTS)})
        obs, native, *_ = raw.step(action)
        row = t % 5  # step t is compared with reference row t mod cycle
        goal = math.exp(-4 * max(0.4 - float(obs[2]), 0.0))
        for i, agent in enumerate(AGENTS):
            th, dth = float(obs[JOINT_ANGLE[i]]), float(obs[JOINT_SPEED[i]])
            pose = _literal_pose(th, float(gait.joint_angles[row, i]))
            vel = math.exp(-1.5 * (dth - float(gait.joint_speeds[row, i])) ** 2)
            w = weights[agent]
            expected = w.native * native + w.goal * goal + w.imitation * (w.pose * pose + w.velocity * vel)
            assert rewards[agent] == pytest.approx(expected, rel=1e-6, abs=1e-9)
            info = infos[agent]
            assert info["reward_native"] == pytest.approx(native, rel=1e-12)
            assert info["reward_goal"] == pytest.approx(goal, rel=1e-9)
            assert info["reward_pose"] == pytest.approx(pose, rel=1e-9)
            assert info["reward_velocity"] == pytest.approx(vel, rel=1e-9)
            assert info["phase"] == pytest.approx(row / 5)


def test_native_weight_one_gives_every_agent_the_gym_return():
    par = parallel_env()
    raw = BipedalWalker()
    par.reset(seed=5)
    raw.reset(seed=5)
    returns = dict.fromkeys(AGENTS, 0.0)
    gym_return = 0.0
    rng = np.random.default_rng(5)
    while par.agents:
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        _, rewards, *_ = par.step({a: action[i : i + 1] for i, a in enumerate(AGENTS)})
        _, r, terminated, *_ = raw.step(action)
        gym_return += r
        for a in AGENTS:
            returns[a] += rewards[a]
    assert terminated  # the random walker fell: the -100 is in the return
    for a in AGENTS:
        assert returns[a] == pytest.approx(gym_return, rel=1e-9)


def _run_episode_rewards(par, steps=5):
    out = []
    for _ in range(steps):
        _, rewards, *_ = par.step({a: np.zeros(1, np.float32) for a in AGENTS})
        out.append([rewards[a] for a in AGENTS])
    return np.array(out)


def test_parallel_weights_change_at_the_next_reset():
    imitation_only = RewardWeights(native=0.0, goal=0.0, imitation=1.0)
    par = parallel_env()
    par.reset(seed=1)
    before = _run_episode_rewards(par, 3)
    par.set_reward_weights({"knee_1": imitation_only})
    still = _run_episode_rewards(par, 3)
    # Mid-episode: the native weights still apply (all agents get the same shared reward).
    assert np.all(still == still[:, :1])
    assert par.reward_weights["knee_1"] == RewardWeights()
    _, infos = par.reset(seed=1)
    after = _run_episode_rewards(par, 3)
    assert par.reward_weights["knee_1"] == imitation_only
    np.testing.assert_array_equal(after[:, :3], before[:, :3])  # same seed, same actions
    assert np.all(after[:, 3] > 0) and np.all(after[:, 3] <= 1)  # imitation terms lie in (0, 1]
    assert not np.allclose(after[:, 3], before[:, 3])


def test_parallel_reset_options_set_weights():
    par = parallel_env()
    par.reset(seed=1, options={"reward_weights": RewardWeights(native=0.0, goal=1.0)})
    _, rewards, _, _, infos = par.step({a: np.zeros(1, np.float32) for a in AGENTS})
    for a in AGENTS:
        assert rewards[a] == pytest.approx(infos[a]["reward_goal"])


def test_vec_env_weights_change_immediately():
    vec = JointWalkerVecEnv(2, seed=0)
    vec.reset()
    zeros = np.zeros((2, 4))
    _, _, r0, *_ , infos = vec.step(zeros)
    np.testing.assert_allclose(r0, np.repeat(infos["reward_native"][:, None], 4, 1).astype(np.float32))
    vec.set_reward_weights({"hip_0": RewardWeights(native=0.0, goal=1.0)})
    _, _, r1, *_ , infos = vec.step(zeros)
    np.testing.assert_allclose(r1[:, 0], infos["reward_goal"].astype(np.float32))
    np.testing.assert_allclose(r1[:, 1:], np.repeat(infos["reward_native"][:, None], 3, 1).astype(np.float32))
    vec.close()
