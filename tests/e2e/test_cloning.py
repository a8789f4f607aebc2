"""Behaviour cloning (`decentral clone`, `decentral.cloning`): the teacher's labels are gymnasium's heuristic
actions, a tiny DAgger reaches a stated action error on held-out teacher states, and its checkpoint evaluates and
starts PPO (`run.init_checkpoint`). Real walkers and real Box2D throughout."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import TINY, one_line_error, run_cli

REPO = Path(__file__).resolve().parents[2]
#: A tiny DAgger: 3 iterations of 8 walkers x 150 steps (3,600 labelled steps), 15 epochs each, ~10 s.
TINY_CLONE = ["--iterations", "3", "--rollout-steps", "150", "--num-envs", "8", "--heldout-envs", "8",
              "--epochs", "15", "--set", "run.progress=false"]
#: The stated action error on held-out teacher states: the tiny clone must explain at least half the label
#: variance (the error of the best constant action, ~0.12 there), and stay below 0.07 in absolute terms. The
#: untrained controller's error is above the variance (checked below), so a fit that does nothing fails both.
MAX_HELDOUT_MSE = 0.07
MAX_HELDOUT_SHARE = 0.5


def _gym_heuristic_episode(seed: int, steps: int):
    """Gymnasium's own loop: BipedalWalker driven by BipedalWalkerHeuristics; (states, actions) of each step."""
    from gymnasium.envs.box2d.bipedal_walker import BipedalWalker, BipedalWalkerHeuristics

    env, controller = BipedalWalker(), BipedalWalkerHeuristics()
    obs, _ = env.reset(seed=seed)
    states, actions = [], []
    for _ in range(steps):
        action = controller.step_heuristic(obs).copy()
        states.append(obs)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return np.array(states), np.array(actions, dtype=np.float32)


def test_the_teacher_labels_are_gymnasiums_heuristic_actions_on_the_same_states():
    from decentral.cloning.teacher import HeuristicTeacher

    states, actions = _gym_heuristic_episode(seed=3, steps=300)
    assert len(states) == 300 and np.abs(actions).max() > 0.5  # it walked: the labels are not trivial
    teacher = HeuristicTeacher(2)
    other = _gym_heuristic_episode(seed=4, steps=300)[0]
    labels = np.stack([teacher.label(np.stack([s, o])) for s, o in zip(states, other)])
    np.testing.assert_array_equal(labels[:, 0], actions)
    # A restarted state machine labels a new episode as a fresh heuristic does; without the restart it differs
    # (the heuristic carries which leg swings and its knee target across the boundary).
    teacher.reset(np.array([True, False]))
    again = np.stack([teacher.label(np.stack([s, o])) for s, o in zip(states, other)])[:, 0]
    np.testing.assert_array_equal(again, actions)
    stale = HeuristicTeacher(1)
    for s in states[:150]:
        stale.label(s[None])
    assert not np.array_equal(np.stack([stale.label(s[None])[0] for s in states[:150]]), actions[:150])


def test_a_teacher_driven_rollout_in_the_batched_walker_replays_gymnasiums_own_episodes():
    """beta = 1 in `JointWalkerVecEnv`: the executed actions, and so the states and labels, are exactly those of
    gymnasium's heuristic loop on the same seeds (the labels line up with the states they were taken in)."""
    from decentral.cloning.dataset import collect
    from decentral.config import load_config
    from decentral.assembly.parts import assemble
    from decentral.assembly.parts import controller_spec_for, make_vec_env

    config = load_config(REPO / "configs" / "default.yaml")
    actor = assemble(config).build_actor()
    env = make_vec_env(config, num_envs=2, seed=11)
    try:
        episodes, stats = collect(actor, env, 1.0, 200, seed=11, rng=np.random.default_rng(0))
    finally:
        env.close()
    assert stats.teacher_steps == stats.steps == 400
    for j in range(2):
        episode = next(e for e in episodes if e.env == j and e.first)
        states, actions = _gym_heuristic_episode(seed=11 + j, steps=200)
        assert len(episode) == len(actions)
        np.testing.assert_array_equal(episode.labels, actions[: len(episode)])
        np.testing.assert_array_equal(episode.obs["hip_0"][:, 0], states[: len(episode), 4])  # hip_0's angle


@pytest.fixture(scope="module")
def clone_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("clone") / "run"
    result = run_cli("clone", "--config", "configs/default.yaml", "--out", out, *TINY_CLONE)
    assert result.returncode == 0, result.stderr
    assert "held-out action MSE" in result.stdout
    return out


def test_a_tiny_dagger_reaches_the_stated_action_error_on_held_out_teacher_states(clone_dir):
    from decentral.cloning.dagger import HELDOUT_SEED, all_learning_phase
    from decentral.cloning.dataset import collect
    from decentral.cloning.fit import action_error
    from decentral.config import load_config
    from decentral.assembly.parts import assemble
    from decentral.assembly.parts import controller_spec_for, make_vec_env

    report = json.loads((clone_dir / "cloning.json").read_text())
    figures = report["figures"]
    assert [row["beta"] for row in report["history"]] == [1.0, 0.5, 0.25]
    assert figures["teacher_steps"] < figures["rollout_steps"] == 3 * 8 * 150
    assert figures["heldout_teacher_steps"] > 8 * 100
    assert figures["heldout_teacher_mse"] < MAX_HELDOUT_MSE, figures
    assert figures["heldout_teacher_mse"] < MAX_HELDOUT_SHARE * figures["heldout_label_variance"], figures
    # The same held-out states, measured again here from the checkpoint: the figure is the checkpoint's, and an
    # untrained controller of the same wiring is far from it.
    config = load_config(REPO / "configs" / "default.yaml")
    spec = controller_spec_for(config)
    env = make_vec_env(config, num_envs=8, seed=HELDOUT_SEED)
    fresh = assemble(config, spec).build_actor()
    try:
        heldout, _ = collect(fresh, env, 1.0, 150, seed=HELDOUT_SEED, rng=np.random.default_rng(0))
    finally:
        env.close()
    payload = torch.load(clone_dir / "checkpoints" / "model_0.pt", weights_only=False)
    cloned = assemble(config, spec).build_actor()
    cloned.load_state_dict(payload["algorithm"]["actor_state_dict"])
    measured = action_error(cloned, heldout)["mse"]
    untrained = action_error(fresh, heldout)["mse"]
    assert measured < MAX_HELDOUT_MSE
    assert untrained > figures["heldout_label_variance"] * 0.9 > measured
    assert payload["phase"] == all_learning_phase(config) == 1


def test_the_clone_evaluates_directly_with_every_network_acting(clone_dir, tmp_path):
    from decentral.assembly.policy import load_trained_policy

    policy = load_trained_policy(clone_dir)
    assert policy.learning.all() and policy.iteration == 0  # no agent replaced by the reference's actions
    result = run_cli("evaluate", clone_dir, "--episodes", "1", "--out", tmp_path / "eval")
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    assert summary["episodes"] == 1 if "episodes" in summary else True
    assert "iteration 0" in result.stdout


def test_train_starts_from_the_clone_with_its_weights_and_its_own_action_std(clone_dir, tmp_path):
    from decentral.config import load_config
    from decentral.training import training_runner

    checkpoint = clone_dir / "checkpoints" / "model_0.pt"
    config = load_config(REPO / "configs" / "cloned_ppo.yaml", [f"run.init_checkpoint={checkpoint}",
                                                                  "ppo.init_noise_std=0.3", "env.num_envs=4",
                                                                  "ppo.num_mini_batches=2"])
    runner = training_runner(config, tmp_path / "direct")
    from decentral.cloning.warm_start import load_initial_actor

    assert "actor initialised from" in load_initial_actor(runner.alg.actor, config, runner.controller_spec)
    stored = torch.load(checkpoint, weights_only=False)["algorithm"]["actor_state_dict"]
    for name, value in runner.alg.actor.state_dict().items():
        if name.startswith("distribution."):
            assert torch.allclose(value, torch.full_like(value, 0.3)), name  # the run's init_noise_std
        else:
            assert torch.equal(value, stored[name].to(value.dtype)), name
    run_dir = tmp_path / "ppo"
    result = run_cli("train", "--config", "configs/cloned_ppo.yaml", "--run-dir", run_dir, *TINY,
                     "--set", "run.iterations=1", "--set", f"run.init_checkpoint={checkpoint}")
    assert result.returncode == 0, result.stderr
    assert (run_dir / "checkpoints" / "model_1.pt").is_file()
    assert "note:" not in result.stderr  # one phase in which everybody learns: the clone's networks all act


def test_init_checkpoint_errors_are_one_line(clone_dir, tmp_path):
    missing = one_line_error(run_cli("train", "--run-dir", tmp_path / "a", *TINY,
                                     "--set", f"run.init_checkpoint={tmp_path / 'none.pt'}"))
    assert "run.init_checkpoint" in missing and "not found" in missing
    other = one_line_error(run_cli("train", "--run-dir", tmp_path / "b", *TINY, "--set", "brain.seed=5",
                                   "--set", f"run.init_checkpoint={clone_dir / 'checkpoints' / 'model_0.pt'}"))
    assert "wired differently" in other
    assert not (tmp_path / "b" / "checkpoints").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    folder = one_line_error(run_cli("train", "--run-dir", tmp_path / "c", *TINY,
                                    "--set", f"run.init_checkpoint={empty}"))
    assert "without checkpoints" in folder


def test_the_default_schedule_with_a_clone_says_the_knees_start_frozen(clone_dir, tmp_path):
    result = run_cli("train", "--run-dir", tmp_path / "run", *TINY, "--set", "run.iterations=1",
                     "--set", f"run.init_checkpoint={clone_dir}")  # a run folder: its latest checkpoint
    assert result.returncode == 0, result.stderr
    assert "note: run.init_checkpoint is set, but schedule phase 0 learns only hip" in result.stderr


def test_clone_refuses_bad_options_and_a_folder_it_did_not_write(tmp_path):
    assert "--iterations must be in" in one_line_error(run_cli("clone", "--out", tmp_path / "x", "--iterations", "0"))
    assert "--beta must be in" in one_line_error(run_cli("clone", "--out", tmp_path / "x", "--beta", "1.5"))
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    assert "is not empty" in one_line_error(run_cli("clone", "--out", busy, *TINY_CLONE))
    assert (busy / "notes.txt").read_text() == "mine"
    assert "single-agent" in one_line_error(run_cli("clone", "--out", tmp_path / "m", *TINY_CLONE,
                                                    "--config", "configs/mlp_baseline.yaml"))
