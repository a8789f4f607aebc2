"""Frozen agents hold the reference gait's action at the current phase, step by step, in training and in
evaluation; `decentral evaluate` reports the per-joint imitation score (report eq. 1)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from decentral.config import load_config
from decentral.assembly.parts import load_reference
from decentral.runners.train_runner import DecentralRunner
from decentral.training import training_runner

KNEES, HIPS = [1, 3], [0, 2]  # columns of knee_0, knee_1 and hip_0, hip_1 in agent order
# max_cycles 20: episodes end (and the reference phase restarts) inside a 16-step rollout.
TINY = ["env.num_envs=2", "env.max_cycles=20", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=1",
        "ppo.num_learning_epochs=1", "run.progress=false", "run.export=false"]
HIPS_FIRST = "schedule.phases=[{start_iteration: 0, learn: [hip]}, {start_step: 33, learn: [all]}]"  # 32 per it.


def record_applied_actions(runner: DecentralRunner) -> list[tuple[np.ndarray, np.ndarray]]:
    """(actions that reached the physics, each env's episode step before it) for every vector-env step.

    The episode steps are counted here, from the dones the environment returns, not read from it."""
    vec, log = runner.env.vec, []
    episode_step = np.zeros(vec.num_envs, dtype=int)
    real_step = vec.step

    def step(actions):
        log.append((np.array(actions, copy=True), episode_step.copy()))
        out = real_step(actions)
        terminated, truncated = out[3], out[4]
        episode_step[:] = np.where(terminated | truncated, 0, episode_step + 1)
        return out

    vec.step = step
    return log


def test_frozen_agents_hold_the_reference_action_in_training(tmp_path):
    runner = training_runner(load_config(None, TINY + [HIPS_FIRST, "run.iterations=3"]), tmp_path)
    log = record_applied_actions(runner)
    runner.train(3)  # iterations 0 and 1: knees frozen; iteration 2 (64 >= 33 env steps): all learn
    reference = load_reference(runner.config).actions
    assert len(log) == 3 * 16
    frozen, learning = log[:32], log[32:]
    assert any((steps == 0).any() for _, steps in frozen[1:])  # an episode ended and the reference restarted
    for actions, steps in frozen:
        expected = np.clip(reference[steps % len(reference)], -1, 1)
        np.testing.assert_array_equal(actions[:, KNEES], expected[:, KNEES])
    # The hips act on their own (otherwise the check above could not tell frozen from learning agents) ...
    assert not all(np.array_equal(a[:, HIPS], np.clip(reference[s % len(reference)], -1, 1)[:, HIPS])
                   for a, s in frozen)
    # ... and so do the knees once the phase that frees them has started.
    assert not all(np.array_equal(a[:, KNEES], np.clip(reference[s % len(reference)], -1, 1)[:, KNEES])
                   for a, s in learning)


@pytest.fixture(scope="module")
def knees_frozen_run(tmp_path_factory) -> Path:
    """A one-iteration run whose checkpoint is in the hips-only phase (knees frozen)."""
    run_dir = tmp_path_factory.mktemp("knees_frozen")
    config = load_config(None, TINY + ["env.max_cycles=60", HIPS_FIRST, "run.iterations=1"])
    training_runner(config, run_dir).train(1)
    return run_dir


def test_frozen_agents_hold_the_reference_action_in_evaluation(knees_frozen_run):
    from decentral.assembly.policy import load_trained_policy
    from decentral.evaluation.rollout import run_episode

    policy = load_trained_policy(knees_frozen_run)
    assert policy.learning.tolist() == [True, False, True, False]
    trace = run_episode(policy, seed=3)
    reference = load_reference(policy.config)
    expected = np.clip(reference.actions[reference.phase_index(np.arange(trace.length))], -1, 1)
    np.testing.assert_array_equal(trace.actions[:, KNEES], expected[:, KNEES])
    assert not np.array_equal(trace.actions[:, HIPS], expected[:, HIPS])


def test_evaluate_reports_the_per_joint_imitation_score(knees_frozen_run, capsys):
    from decentral.cli import main
    from decentral.assembly.policy import load_trained_policy
    from decentral.evaluation.rollout import run_episode

    assert main(["evaluate", str(knees_frozen_run), "--episodes", "2", "--seed", "3", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((knees_frozen_run / "eval" / "summary.json").read_text())
    agents = ["hip_0", "knee_0", "hip_1", "knee_1"]
    assert list(summary["imitation"]) == agents and len(summary["imitation_per_episode"]) == 2
    for agent in agents:
        for term in ("pose", "velocity"):
            per_episode = [episode[agent][term] for episode in summary["imitation_per_episode"]]
            assert 0 < summary["imitation"][agent][term] <= 1
            assert summary["imitation"][agent][term] == pytest.approx(np.mean(per_episode), abs=1e-4)
    # Eq. 1 recomputed from the first episode's joint angles and speeds against the reference row of each step.
    policy = load_trained_policy(knees_frozen_run)
    trace = run_episode(policy, seed=3)
    reference = load_reference(policy.config)
    rows = reference.phase_index(np.arange(1, trace.length + 1))  # the reward of step t uses the state after it
    angle, ref_angle = trace.joint_angles, reference.joint_angles[rows]
    pose = np.exp(-((np.cos(angle) - np.cos(ref_angle)) ** 2 + (np.sin(angle) - np.sin(ref_angle)) ** 2))
    speed = np.exp(-1.5 * (trace.joint_speeds - reference.joint_speeds[rows]) ** 2)
    first = summary["imitation_per_episode"][0]
    np.testing.assert_allclose([first[a]["pose"] for a in agents], pose.mean(axis=0), atol=1e-4)
    np.testing.assert_allclose([first[a]["velocity"] for a in agents], speed.mean(axis=0), atol=1e-4)
    # The text report names the score too.
    assert main(["evaluate", str(knees_frozen_run), "--episodes", "1", "--seed", "3"]) == 0
    text = capsys.readouterr().out
    assert "imitation r_P/r_V per joint" in text and f"knee_0 {first['knee_0']['pose']:.2f}/" in text
