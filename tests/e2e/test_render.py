"""Watching the walker as PettingZoo and Gymnasium users do: `render_mode="human"` (headless here, through SDL's
dummy video driver), PettingZoo's own render and max-cycles tests, and the standard SuperSuit pipeline."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli, run_cli_subprocess
from pettingzoo.test import max_cycles_test, render_test

import envs.joint_walker as joint_walker
from envs.joint_walker import AGENTS, env, metadata, parallel_env


@pytest.fixture
def headless(monkeypatch):
    """SDL's dummy video driver: a real pygame display without a screen (set before pygame opens one)."""
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def test_render_modes_are_human_and_rgb_array():
    assert metadata["render_modes"] == ["human", "rgb_array"]
    with pytest.raises(ValueError, match="render_mode must be None or one of"):
        parallel_env(render_mode="ansi")


@pytest.mark.filterwarnings("ignore:.*found no display")
def test_pettingzoo_render_test(headless):
    render_test(env)  # the AEC env, every render mode in metadata, "human" first


def test_human_mode_draws_a_window_at_every_step(headless):
    import pygame

    par = parallel_env(render_mode="human", max_cycles=5)
    with pytest.warns(UserWarning, match="found no display"):  # the dummy driver shows nothing: say so
        par.reset(seed=0)
    window = pygame.display.get_surface()
    assert window is not None and window.get_size() == (600, 400)  # gymnasium's BipedalWalker viewport
    first = pygame.surfarray.array3d(window).copy()
    assert first.std() > 0  # sky, terrain and walker were drawn
    assert par.render() is None  # "human" returns nothing, as in gymnasium
    while par.agents:
        par.step({a: np.ones(1, dtype=np.float32) for a in par.agents})
    assert not np.array_equal(pygame.surfarray.array3d(window), first)  # the window follows the walker
    par.close()
    assert not pygame.display.get_init()


def test_max_cycles_test():
    max_cycles_test(joint_walker)


def test_supersuit_pipeline():
    ss = pytest.importorskip("supersuit")
    par = parallel_env(max_cycles=30)
    par = ss.pad_observations_v0(par)  # hips see 12 entries, knees 9: pad to one size
    par = ss.agent_indicator_v0(par)  # and append which agent it is
    vec = ss.pettingzoo_env_to_vec_env_v1(par)  # one gymnasium vector env, agents as sub-envs
    obs, infos = vec.reset(seed=0)
    assert vec.num_envs == len(AGENTS)
    assert obs.shape == (len(AGENTS), 12 + len(AGENTS))
    indicator = obs[:, 12:]  # one-hot agent indicator (SuperSuit scales it to the space's bound)
    assert np.array_equal(indicator != 0, np.eye(len(AGENTS), dtype=bool))
    for _ in range(10):
        actions = np.stack([vec.action_space.sample() for _ in range(vec.num_envs)])
        obs, rewards, terminations, truncations, infos = vec.step(actions)
        assert obs.shape == (len(AGENTS), 12 + len(AGENTS)) and rewards.shape == (len(AGENTS),)
        assert np.isfinite(obs).all() and np.isfinite(rewards).all()
    vec.close()


def test_evaluate_render_shows_the_episodes_live(tiny_run, tmp_path):
    # A subprocess: pygame's display state should not outlive this test in the suite's process.
    def cli(*args):
        return run_cli_subprocess(*args, env={"SDL_VIDEODRIVER": "dummy"})

    run_dir = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    result = cli("evaluate", str(run_dir), "--episodes", "1", "--render")
    assert result.returncode == 0, result.stderr
    assert "return" in result.stdout and "found no display" in result.stderr  # headless: it says so
    both = run_cli("evaluate", str(run_dir), "--render", "--video")  # refused before any window opens
    assert both.returncode == 2 and "--render" in both.stderr and len(both.stderr.strip().splitlines()) == 1
