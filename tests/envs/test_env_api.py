"""PettingZoo's own conformance tests on the per-joint walker (parallel and AEC)."""

from __future__ import annotations

import pytest

# Imported by name: a star import would make pytest collect pettingzoo's test_save_obs.
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

from envs.joint_walker import AGENTS, SEED_IMITATION_WEIGHTS, env, metadata, parallel_env, raw_env


def test_metadata():
    assert metadata["name"] == "joint_walker_v0"
    assert metadata["render_modes"] == ["human", "rgb_array"]
    assert parallel_env().metadata is metadata


def test_parallel_api():
    parallel_api_test(parallel_env(), num_cycles=1000)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"neighbourhood_k": 0, "lidar": True},
        {"neighbourhood_k": 3, "include_phase_in_state": True, "reward_weights": SEED_IMITATION_WEIGHTS},
        {"include_phase_in_obs": True, "reward_weights": SEED_IMITATION_WEIGHTS},
        {"hardcore": True},
    ],
)
def test_parallel_api_options(kwargs):
    parallel_api_test(parallel_env(**kwargs), num_cycles=300)


def test_parallel_seed():
    parallel_seed_test(parallel_env)


def test_aec_api():
    api_test(env(), num_cycles=1000)


def test_aec_seed():
    seed_test(env, num_cycles=200)


def test_raw_env_is_aec_of_the_parallel_env():
    aec = raw_env(max_cycles=7)
    aec.reset(seed=0)
    assert aec.agents == list(AGENTS)
    assert aec.unwrapped.max_cycles == 7
    assert aec.state().shape == (24,)


def test_agents_live_and_end_together():
    par = parallel_env(max_cycles=5)
    par.reset(seed=0)
    for t in range(5):
        _, _, term, trunc, _ = par.step({a: par.action_space(a).sample() for a in par.agents})
        assert set(term) == set(trunc) == set(AGENTS)
        assert len(set(trunc.values())) == 1
    assert all(trunc.values()) and par.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        par.step({a: [0.0] for a in AGENTS})


def test_missing_action_is_an_error():
    par = parallel_env()
    par.reset(seed=0)
    with pytest.raises(KeyError, match="knee_1"):
        par.step({a: [0.0] for a in AGENTS[:3]})


def test_render_rgb_array():
    par = parallel_env(render_mode="rgb_array")
    par.reset(seed=0)
    frame = par.render()
    assert frame.ndim == 3 and frame.shape[2] == 3
    par.close()
    with pytest.raises(ValueError):
        parallel_env(render_mode="ansi")
