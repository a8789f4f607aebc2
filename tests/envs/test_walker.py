"""The project's walker tick (`envs.joint_walker.walker.Walker`) is gymnasium's `BipedalWalker.step`, bitwise.

Both are stepped side by side with the same actions; every observation's bytes, every reward (value and type:
gymnasium's reward is float32 for float32 actions) and every flag must be equal, over falls, the finish line,
both terrains and every action dtype gymnasium accepts. A difference anywhere would change every result of the
project, so the test compares bytes, not floats to a tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker, BipedalWalkerHeuristics

from envs.joint_walker.spec import LIDAR
from envs.joint_walker.walker import Walker


def _same_step(gym_result, ours) -> None:
    (obs_g, rew_g, term_g, trunc_g, _), (obs_o, rew_o, term_o, trunc_o, _) = gym_result, ours
    assert obs_g.dtype == obs_o.dtype and obs_g.tobytes() == obs_o.tobytes()
    assert type(rew_g) is type(rew_o) and rew_g == rew_o
    assert (term_g, trunc_g) == (term_o, trunc_o)


def _episodes(hardcore: bool, actions_of, episodes: int, steps: int) -> dict:
    """Step gymnasium's walker and ours side by side; count what the episodes covered."""
    theirs, ours = BipedalWalker(hardcore=hardcore), Walker(hardcore=hardcore)
    seen = {"steps": 0, "falls": 0, "finished": 0}
    try:
        for episode in range(episodes):
            obs_g, _ = theirs.reset(seed=episode)
            obs_o, _ = ours.reset(seed=episode)
            assert obs_g.tobytes() == obs_o.tobytes()
            for t in range(steps):
                action = actions_of(obs_g, t)
                result = theirs.step(action)
                _same_step(result, ours.step(action.copy() if isinstance(action, np.ndarray) else action))
                seen["steps"] += 1
                obs_g = result[0]
                if result[2]:
                    seen["falls" if theirs.game_over or theirs.hull.position[0] < 0 else "finished"] += 1
                    break
            assert theirs.hull.position == ours.hull.position and theirs.scroll == ours.scroll
    finally:
        theirs.close()
        ours.close()
    return seen


@pytest.mark.parametrize("hardcore", [False, True])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_random_actions_give_gymnasiums_steps_bitwise(hardcore, dtype):
    """Actions beyond [-1, 1] (clipped), exact zeros (np.sign(0)), until the walker falls."""
    rng = np.random.default_rng(7)

    def actions_of(_obs, t):
        action = rng.uniform(-1.4, 1.4, 4).astype(dtype)
        if t % 7 == 0:
            action[t % 4] = 0.0
        return action

    seen = _episodes(hardcore, actions_of, episodes=4, steps=400)
    assert seen["falls"] >= 2  # the falls' reward of -100 was compared too


def test_other_action_types_give_gymnasiums_steps_bitwise():
    """Integer arrays (gymnasium's own reset steps with one), Python lists, -0.0 entries."""
    choices = [np.array([1, -1, 0, 1]), [0.5, -0.25, 1.5, -2.0], np.array([-0.0, 0.0, 0.7, -0.7], np.float32)]
    _episodes(False, lambda _obs, t: choices[t % len(choices)], episodes=1, steps=40)


def test_a_walking_gait_to_the_finish_gives_gymnasiums_steps_bitwise():
    """gymnasium's scripted walker, long episodes over varied ground; seed 1 walks to the finish line."""
    heuristics = BipedalWalkerHeuristics()
    seen = _episodes(False, lambda obs, _t: heuristics.step_heuristic(obs).astype(np.float32), episodes=2,
                     steps=2000)
    assert seen["steps"] > 1500


def test_without_ray_casts_the_physics_is_the_same_and_the_lidar_reads_nan():
    walker, blind = Walker(), Walker(lidar_rays=False)
    rng = np.random.default_rng(3)
    obs, _ = walker.reset(seed=11)
    obs_blind, _ = blind.reset(seed=11)
    others = [i for i in range(24) if i not in LIDAR]
    for _ in range(200):
        action = rng.uniform(-1, 1, 4).astype(np.float32)
        obs, reward, terminated, *_ = walker.step(action)
        obs_blind, reward_blind, terminated_blind, *_ = blind.step(action)
        assert obs[others].tobytes() == obs_blind[others].tobytes() and reward == reward_blind
        assert np.isnan(obs_blind[list(LIDAR)]).all() and np.isfinite(obs[list(LIDAR)]).all()
        if terminated:
            assert terminated_blind
            break
    assert walker.hull.position == blind.hull.position
