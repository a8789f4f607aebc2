"""Agent specification and wiring: observation entries and motors per agent."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.envs.box2d.bipedal_walker import MOTORS_TORQUE, SPEED_HIP, SPEED_KNEE, BipedalWalker

from envs.joint_walker import AGENTS, JointWalkerSpec, JointWalkerVecEnv, parallel_env

HULL = [0, 1, 2, 3]
LIDAR = list(range(14, 24))
# Written out by hand from gymnasium's observation layout (see envs/joint_walker/spec.py):
# own angle, own speed, own contact, hull, neighbours (angle, speed), other leg's contact.
EXPECTED = {
    0: {
        "hip_0": [4, 5, 8, *HULL],
        "knee_0": [6, 7, 8, *HULL],
        "hip_1": [9, 10, 13, *HULL],
        "knee_1": [11, 12, 13, *HULL],
    },
    1: {
        "hip_0": [4, 5, 8, *HULL, 6, 7, 9, 10, 13],
        "knee_0": [6, 7, 8, *HULL, 4, 5],
        "hip_1": [9, 10, 13, *HULL, 11, 12, 4, 5, 8],
        "knee_1": [11, 12, 13, *HULL, 9, 10],
    },
    2: {
        "hip_0": [4, 5, 8, *HULL, 6, 7, 9, 10, 11, 12, 13],
        "knee_0": [6, 7, 8, *HULL, 4, 5, 9, 10, 13],
        "hip_1": [9, 10, 13, *HULL, 11, 12, 4, 5, 6, 7, 8],
        "knee_1": [11, 12, 13, *HULL, 9, 10, 4, 5, 8],
    },
    3: {
        "hip_0": [4, 5, 8, *HULL, 6, 7, 9, 10, 11, 12, 13],
        "knee_0": [6, 7, 8, *HULL, 4, 5, 9, 10, 11, 12, 13],
        "hip_1": [9, 10, 13, *HULL, 11, 12, 4, 5, 6, 7, 8],
        "knee_1": [11, 12, 13, *HULL, 9, 10, 4, 5, 6, 7, 8],
    },
}


@pytest.mark.parametrize("k", [0, 1, 2, 3])
@pytest.mark.parametrize("lidar", [False, True])
def test_obs_indices_match_the_hand_written_layout(k, lidar):
    spec = JointWalkerSpec(neighbourhood_k=k, lidar=lidar)
    for agent in AGENTS:
        expected = EXPECTED[k][agent] + (LIDAR if lidar else [])
        assert spec.obs_indices[agent].tolist() == expected
        assert spec.obs_dim(agent) == len(expected)
        assert spec.observation_space(agent).shape == (len(expected),)


def test_large_k_sees_everything_once():
    spec = JointWalkerSpec(neighbourhood_k=10)
    for agent in AGENTS:
        assert sorted(spec.obs_indices[agent].tolist()) == list(range(14))


def test_spaces_are_cached_objects_and_state_dim():
    spec = JointWalkerSpec()
    for agent in AGENTS:
        assert spec.observation_space(agent) is spec.observation_space(agent)
        assert spec.action_space(agent) is spec.action_space(agent)
        space = spec.action_space(agent)
        assert space.shape == (1,) and space.low[0] == -1 and space.high[0] == 1
    assert spec.action_index == {"hip_0": 0, "knee_0": 1, "hip_1": 2, "knee_1": 3}
    assert spec.state_dim == 24
    assert JointWalkerSpec(include_phase_in_state=True).state_dim == 26
    with pytest.raises(ValueError):
        JointWalkerSpec(neighbourhood_k=-1)
    with pytest.raises(TypeError):
        JointWalkerSpec(neighbourhood_k=1.5)


def test_phase_in_obs_appends_the_clock_to_every_agent():
    plain, clocked = JointWalkerSpec(), JointWalkerSpec(include_phase_in_obs=True)
    obs = np.random.default_rng(0).uniform(0, 1, (3, 24)).astype(np.float32)  # inside every entry's bounds
    phase = np.array([0.0, 0.25, 0.5])
    split, split_clocked = plain.split_observation(obs), clocked.split_observation(obs, phase)
    for agent in AGENTS:
        assert clocked.obs_dim(agent) == plain.obs_dim(agent) + 2
        np.testing.assert_array_equal(split_clocked[agent][:, :-2], split[agent])
        np.testing.assert_allclose(split_clocked[agent][:, -2:], [[0, 1], [1, 0], [0, -1]], atol=1e-6)
        space = clocked.observation_space(agent)
        assert space.shape == (clocked.obs_dim(agent),)
        assert space.low[-2:].tolist() == [-1, -1] and space.high[-2:].tolist() == [1, 1]
        assert space.contains(split_clocked[agent][1])
    one = clocked.split_observation(obs[1], 0.25)["hip_0"]
    np.testing.assert_array_equal(one, split_clocked["hip_0"][1])
    assert clocked.state_dim == 24  # the critic's state is include_phase_in_state's business
    with pytest.raises(ValueError, match="needs the reference phase"):
        clocked.split_observation(obs)
    with pytest.raises(ValueError, match="does not match"):
        clocked.split_observation(obs, 0.25)


def test_parallel_env_and_vec_env_share_the_spec_definition():
    par = parallel_env(neighbourhood_k=2, lidar=True)
    vec = JointWalkerVecEnv(1, neighbourhood_k=2, lidar=True)
    assert par.spec == vec.spec
    for agent in AGENTS:
        assert par.spec.obs_indices[agent].tolist() == vec.spec.obs_indices[agent].tolist()
    vec.close()


@pytest.mark.parametrize("k", [0, 1, 2])
def test_observations_hold_exactly_the_spec_entries(k):
    par = parallel_env(neighbourhood_k=k, lidar=True)
    raw = BipedalWalker()
    obs, _ = par.reset(seed=4)
    raw_obs, _ = raw.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(30):
        for agent in AGENTS:
            expected = raw_obs[EXPECTED[k][agent] + LIDAR]
            np.testing.assert_array_equal(obs[agent], expected)
            assert obs[agent].dtype == np.float32
            assert par.observation_space(agent).contains(obs[agent])
        np.testing.assert_array_equal(par.state(), raw_obs)
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        obs, *_ = par.step({a: action[i : i + 1] for i, a in enumerate(AGENTS)})
        raw_obs, *_ = raw.step(action)


def _joint_motors(walker):
    return [(j.motorSpeed, j.GetMaxMotorTorque()) for j in walker.joints]


@pytest.mark.parametrize("agent", AGENTS)
def test_each_agent_drives_exactly_its_joint_motor(agent):
    par = parallel_env()
    raw = BipedalWalker()
    par.reset(seed=7)
    raw.reset(seed=7)
    i = AGENTS.index(agent)
    for value in (0.6, -0.3, 1.0):
        actions = {a: np.zeros(1, np.float32) for a in AGENTS}
        actions[agent] = np.array([value], np.float32)
        assembled = np.zeros(4, np.float32)
        assembled[par.spec.action_index[agent]] = value
        par.step(actions)
        raw_obs, *_ = raw.step(assembled)
        motors = _joint_motors(par.unwrapped_walker)
        assert motors == _joint_motors(raw)
        np.testing.assert_array_equal(par.state(), raw_obs)
        # Only the agent's own joint gets torque; the others are limp (0 torque, 0 speed).
        rated = SPEED_HIP if agent.startswith("hip") else SPEED_KNEE
        for j, (speed, torque) in enumerate(motors):
            if j == i:
                assert speed == pytest.approx(rated * np.sign(value))
                assert torque == pytest.approx(MOTORS_TORQUE * abs(value))
            else:
                assert speed == 0.0 and torque == 0.0


def test_joint_order_is_hip_then_knee_per_leg():
    """The motor joints[i] driven by action i is the hip (hull-thigh) or knee (thigh-shin) the agent is named after."""
    par = parallel_env()
    par.reset(seed=0)
    walker = par.unwrapped_walker
    for i, agent in enumerate(AGENTS):
        joint, leg = walker.joints[i], int(agent[-1])
        if agent.startswith("hip"):
            assert joint.bodyA == walker.hull and joint.bodyB == walker.legs[2 * leg]
        else:
            assert joint.bodyA == walker.legs[2 * leg] and joint.bodyB == walker.legs[2 * leg + 1]
    # SWIG wrappers compare by the underlying body: a wrong pairing must fail.
    assert walker.joints[1].bodyA != walker.hull
