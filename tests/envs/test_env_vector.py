"""Training path: JointWalkerVecEnv against parallel_env, auto-reset, workers."""

from __future__ import annotations

import numpy as np
import pytest

from envs.joint_walker import AGENTS, JointWalkerVecEnv, RewardWeights, parallel_env

WEIGHTS = {
    "hip_0": RewardWeights(native=1.0, goal=0.2, imitation=0.8),
    "knee_0": RewardWeights(native=0.0, goal=0.3, imitation=0.7, pose=0.5, velocity=0.5),
    "hip_1": RewardWeights(native=0.5, goal=0.0, imitation=1.0, pose=1.0, velocity=0.0),
    "knee_1": RewardWeights(native=0.1, goal=0.9, imitation=0.1),
}
OPTIONS = dict(max_cycles=90, neighbourhood_k=2, lidar=True, reward_weights=WEIGHTS, include_phase_in_state=True,
               include_phase_in_obs=True)


def _actions(steps, num_envs, seed=0):
    # Random torques: the walker falls (termination) within ~100 steps; max_cycles=90 truncates the rest.
    return np.random.default_rng(seed).uniform(-1, 1, (steps, num_envs, 4)).astype(np.float32)


def test_vec_env_equals_parallel_env_across_auto_resets():
    num_envs, seed, steps = 3, 11, 300
    vec = JointWalkerVecEnv(num_envs, seed=seed, **OPTIONS)
    pars = [parallel_env(**OPTIONS) for _ in range(num_envs)]
    vobs, vstate = vec.reset()
    pobs = [p.reset(seed=seed + j)[0] for j, p in enumerate(pars)]
    returns = np.zeros(num_envs)
    lengths = np.zeros(num_envs, dtype=int)
    finished = {"terminated": 0, "truncated": 0}
    for t, action in enumerate(_actions(steps, num_envs)):
        for j, p in enumerate(pars):
            for a in AGENTS:
                np.testing.assert_array_equal(vobs[a][j], pobs[j][a])
            np.testing.assert_array_equal(vstate[j], p.state())
        np.testing.assert_array_equal(vec.reference_actions(), [np.concatenate([p.reference_actions()[a] for a in AGENTS]) for p in pars])

        vobs, vstate, vrew, vterm, vtrunc, infos = vec.step(action)
        assert vrew.shape == (num_envs, 4) and vrew.dtype == np.float32
        for j, p in enumerate(pars):
            obs_j, rew, term, trunc, pinfo = p.step({a: action[j, i : i + 1] for i, a in enumerate(AGENTS)})
            for i, a in enumerate(AGENTS):
                assert vrew[j, i] == pytest.approx(rew[a], rel=1e-6, abs=1e-6)
                assert infos["reward_pose"][j, i] == pytest.approx(pinfo[a]["reward_pose"], rel=1e-12)
                assert infos["reward_velocity"][j, i] == pytest.approx(pinfo[a]["reward_velocity"], rel=1e-12)
                np.testing.assert_array_equal(infos["final_observation"][a][j], obs_j[a])
            assert infos["reward_goal"][j] == pytest.approx(pinfo["hip_0"]["reward_goal"], rel=1e-12)
            assert infos["reward_native"][j] == pinfo["hip_0"]["reward_native"]
            np.testing.assert_array_equal(infos["final_state"][j], p.state())
            assert vterm[j] == term["hip_0"] and vtrunc[j] == trunc["hip_0"]
            returns[j] += pinfo["hip_0"]["reward_native"]
            lengths[j] += 1
            if term["hip_0"] or trunc["hip_0"]:
                finished["terminated" if term["hip_0"] else "truncated"] += 1
                assert infos["_episode"][j]
                assert infos["episode_return"][j] == pytest.approx(returns[j], rel=1e-9)
                assert infos["episode_length"][j] == lengths[j]
                returns[j], lengths[j] = 0.0, 0
                obs_j, _ = p.reset()  # unseeded: continues the env's RNG, like the vec env's auto-reset
            else:
                assert not infos["_episode"][j]
                assert np.isnan(infos["episode_return"][j]) and infos["episode_length"][j] == -1
            pobs[j] = obs_j
    # The comparison crossed both kinds of episode end.
    assert finished["terminated"] >= 1 and finished["truncated"] >= 1
    vec.close()


def test_shapes_and_dtypes():
    vec = JointWalkerVecEnv(4, seed=0, neighbourhood_k=1)
    obs, state = vec.reset()
    assert set(obs) == set(AGENTS) and vec.agents == AGENTS
    for a in AGENTS:
        assert obs[a].shape == (4, vec.spec.obs_dim(a)) and obs[a].dtype == np.float32
    assert state.shape == (4, 24) and state.dtype == np.float32
    obs, state, rew, term, trunc, infos = vec.step(np.zeros((4, 4)))
    assert term.dtype == bool and trunc.dtype == bool and term.shape == (4,)
    assert infos["reward_pose"].shape == (4, 4) and infos["reward_goal"].shape == (4,)
    assert vec.reference_actions().shape == (4, 4)
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((4, 3)))
    vec.close()
    with pytest.raises(RuntimeError, match="reset"):
        JointWalkerVecEnv(1).step(np.zeros((1, 4)))


def test_seeding_is_reproducible_and_per_env():
    a = JointWalkerVecEnv(2, seed=3)
    b = JointWalkerVecEnv(2, seed=3)
    oa, sa = a.reset()
    ob, sb = b.reset()
    np.testing.assert_array_equal(sa, sb)
    assert not np.array_equal(sa[0], sa[1])  # env j is seeded with seed + j
    np.testing.assert_array_equal(a.reset(seed=4)[1][0], sa[1])  # env 0 with seed 4 == env 1 with 3 + 1
    a.close()
    b.close()


def test_workers_give_the_same_results():
    """The first share of the envs is stepped in this process while worker processes step the others: the same
    observations, rewards and ends, in env order, whatever the split (4 envs into 1, 2 or 3 shares)."""
    actions = _actions(120, 4, seed=1)
    results = []
    for workers in (1, 2, 3):
        with JointWalkerVecEnv(4, seed=21, workers=workers, max_cycles=50) as vec:
            assert len(vec._remotes) == workers - 1 and vec._local.n == -(-4 // workers)
            _, state = vec.reset()
            states, rewards, dones = [state], [], []
            for action in actions:
                _, state, rew, term, trunc, _ = vec.step(action)
                states.append(state)
                rewards.append(rew)
                dones.append(term | trunc)
            results.append((np.array(states), np.array(rewards), np.array(dones)))
    for other in results[1:]:
        for x, y in zip(results[0], other):
            np.testing.assert_array_equal(x, y)
    assert results[0][2].any()


@pytest.mark.parametrize("workers", [1, 2])
def test_walkers_without_lidar_rays_move_the_same(workers):
    """`lidar_rays=False` (evaluations whose actors read no lidar) skips the ray casts: the physics, rewards and
    every non-lidar entry are bitwise those with rays, across auto-resets and with a body; the lidar reads NaN."""
    from envs.joint_walker.body import BodyRanges
    from envs.joint_walker.spec import LIDAR

    actions = _actions(150, 4, seed=3)
    results = []
    for rays in (True, False):
        with JointWalkerVecEnv(4, seed=5, workers=workers, max_cycles=60, lidar_rays=rays,
                               body=BodyRanges(friction=(0.6, 1.2), push_step=(5, 20), push_impulse=(10.0, 30.0))) as vec:
            obs, state = vec.reset()
            states, rewards, agent_obs = [state], [], [obs["hip_0"]]
            for action in actions:
                obs, state, rew, term, trunc, infos = vec.step(action)
                states.append(state)
                rewards.append(rew)
                agent_obs.append(obs["hip_0"])
            results.append((np.array(states), np.array(rewards), np.array(agent_obs)))
    (states, rewards, agent_obs), (states_off, rewards_off, agent_obs_off) = results
    others = [i for i in range(states.shape[-1]) if i not in LIDAR]
    np.testing.assert_array_equal(states[..., others], states_off[..., others])
    np.testing.assert_array_equal(rewards, rewards_off)
    np.testing.assert_array_equal(agent_obs, agent_obs_off)
    assert np.isnan(states_off[..., list(LIDAR)]).all()
    assert np.isfinite(states[..., list(LIDAR)]).all() and (states[..., list(LIDAR)] < 1.0).any()  # rays hit


def test_lidar_observations_need_the_rays():
    with pytest.raises(ValueError, match="lidar_rays=False"):
        JointWalkerVecEnv(2, lidar=True, lidar_rays=False)


@pytest.mark.parametrize("workers", [1, 2])
def test_without_auto_reset_finished_walkers_stay_at_their_end(workers):
    """`auto_reset=False` (an evaluation): an env that finishes returns its final observation, not a new episode's,
    reports the same episode as with auto-reset, and cannot be stepped again before `reset` (leave it out with
    `active`); the others go on bitwise as with auto-reset."""
    actions = _actions(120, 4, seed=2)
    runs = {}
    for auto in (True, False):
        with JointWalkerVecEnv(4, seed=9, workers=workers, max_cycles=50, auto_reset=auto) as vec:
            obs, state = vec.reset()
            running = np.ones(4, dtype=bool)
            states, returns = [], np.full(4, np.nan)
            for action in actions:
                if not running.any():
                    break
                obs, state, _, term, trunc, infos = vec.step(action, active=running)
                states.append(np.where(running[:, None], infos["final_state"], np.nan))
                if not auto:
                    # the returned state of a finished env is its final one
                    np.testing.assert_array_equal(state[term | trunc], infos["final_state"][term | trunc])
                returns[infos["_episode"]] = infos["episode_return"][infos["_episode"]]
                running &= ~(term | trunc)
            runs[auto] = (np.array(states), returns)
            if not auto:
                with pytest.raises(RuntimeError, match="auto_reset is off"):
                    vec.step(actions[0])
                vec.reset()
                vec.step(actions[0])  # a reset starts them again
    np.testing.assert_array_equal(runs[True][0], runs[False][0])
    np.testing.assert_array_equal(runs[True][1], runs[False][1])
    assert np.isfinite(runs[False][1]).all()
