"""A clock per leg (`env.leg_phase_offset`, issue 36 item 1): leg 1's agents see the phase half a cycle later, on
both env paths; a leg swap is then a half-cycle shift of time; the bilateral controller, the PettingZoo API, the
symmetry and `reference record` agree with it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from decentral.config import load_config
from decentral.errors import UserError
from decentral.assembly.parts import walker_options
from envs.joint_walker import AGENTS, JointWalkerVecEnv, parallel_env
from envs.joint_walker.spec import JOINT_ANGLE, JOINT_SPEED, LEG_CONTACT, JointWalkerSpec

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def _leg_swapped(obs: np.ndarray) -> np.ndarray:
    """The gym observation of the walker with its legs' entries exchanged."""
    swapped = obs.copy()
    for entries in (JOINT_ANGLE, JOINT_SPEED):
        swapped[..., entries] = obs[..., np.asarray(entries).reshape(2, 2)[::-1].reshape(-1)]
    swapped[..., list(LEG_CONTACT)] = obs[..., list(LEG_CONTACT)[::-1]]
    return swapped


def test_leg_1_sees_the_phase_half_a_cycle_later():
    spec = JointWalkerSpec(0, False, include_phase_in_obs=True, leg_phase_offset=0.5)
    obs = np.random.default_rng(0).normal(size=24).astype(np.float32)
    for phase in (0.0, 0.1, 0.37, 0.9):
        split = spec.split_observation(obs, phase)
        for agent in AGENTS:
            shift = 0.5 if agent.endswith("1") else 0.0
            angle = 2 * np.pi * (phase + shift)
            np.testing.assert_allclose(split[agent][-2:], [np.sin(angle), np.cos(angle)], atol=1e-6)
        assert split["hip_1"].shape == spec.observation_space("hip_1").shape
    batch = spec.split_observation(np.stack([obs, obs]), np.array([0.1, 0.6]))
    np.testing.assert_array_equal(batch["hip_1"][0, -2:], batch["hip_0"][1, -2:])  # 0.1 + 0.5 = 0.6


def test_a_leg_swap_is_a_half_cycle_shift_of_time():
    # What leg 1 sees at phase p is what leg 0 would see of the swapped walker at phase p + 1/2: a controller
    # whose legs share their networks (bilateral) acts on leg 1 as on leg 0, half a cycle later.
    spec = JointWalkerSpec(1, False, include_phase_in_obs=True, leg_phase_offset=0.5)
    obs = np.random.default_rng(1).normal(size=24).astype(np.float32)
    for phase in (0.05, 0.3, 0.75):
        now, swapped = spec.split_observation(obs, phase), spec.split_observation(_leg_swapped(obs), phase + 0.5)
        for leg_1, leg_0 in (("hip_1", "hip_0"), ("knee_1", "knee_0")):
            np.testing.assert_allclose(now[leg_1], swapped[leg_0], atol=1e-6)


def test_both_env_paths_give_each_leg_its_clock():
    options = dict(include_phase_in_obs=True, leg_phase_offset=0.5, neighbourhood_k=0)
    env, vec = parallel_env(**options), JointWalkerVecEnv(1, seed=3, **options)
    obs, _ = env.reset(seed=3)
    vec_obs, _ = vec.reset()
    rng = np.random.default_rng(2)
    for step in range(40):
        for agent in AGENTS:
            np.testing.assert_array_equal(obs[agent], vec_obs[agent][0])
        phase = env.phase
        np.testing.assert_allclose(obs["hip_1"][-2:], [np.sin(2 * np.pi * (phase + 0.5)), np.cos(2 * np.pi * (phase + 0.5))],
                                   atol=1e-6)
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        obs, *_ = env.step({a: action[i:i + 1] for i, a in enumerate(AGENTS)})
        vec_obs, *_ = vec.step(action[None])
    env.close()
    vec.close()


def test_the_pettingzoo_api_with_a_clock_per_leg():
    parallel_api_test(parallel_env(include_phase_in_obs=True, leg_phase_offset=0.5, max_cycles=60), num_cycles=60)


def test_the_leg_clock_config_builds_the_bilateral_controller_with_shifted_clocks():
    from decentral.assembly.parts import controller_spec_for

    config = load_config(CONFIGS / "leg_clock.yaml")
    spec = walker_options(config).spec()
    assert spec.leg_phase_offset == 0.5 and config.brain.bilateral
    assert spec.obs_dim("hip_0") == spec.obs_dim("hip_1")  # the shared networks read observations of one size
    assert list(spec.obs_indices["hip_1"][-2:]) == [26, 27] and list(spec.obs_indices["hip_0"][-2:]) == [24, 25]
    controller_spec_for(config)


@pytest.mark.parametrize("sets, expected", [
    (["env.leg_phase_offset=0.5"], "env.include_phase_in_obs"),
    (["env.include_phase_in_obs=true", "env.leg_phase_offset=1.0"], "env.leg_phase_offset"),
    (["env.include_phase_in_obs=true", "env.leg_phase_offset=0.5", "brain.controller=mlp", "ppo.symmetry=augmentation"],
     "does not read it"),  # the MLP baseline reads no clock: refused as an ignored key, before the symmetry
])
def test_a_clock_without_its_inputs_or_with_the_symmetry_is_a_one_line_error(sets, expected):
    with pytest.raises(UserError, match=expected):
        load_config(None, sets)
