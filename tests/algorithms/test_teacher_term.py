"""The decaying cloning term of PPO (`ppo.teacher_coef`, `decentral.cloning.teacher_term`).

- the rollout's teacher labels are gymnasium's scripted walker's own actions: driving the training environment
  with its labels replays the heuristic's episodes on gymnasium's walker, across a fall and the reset after it;
- the labels reach no model: with the term's weight at 0 an update is bitwise the one without labels, on every
  BPTT layout;
- with a weight the term pulls the actor's mean toward the labels, and its weight decays to 0 as configured;
- a config asking for it where it cannot work is refused in one line.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker, BipedalWalkerHeuristics

from decentral.cloning.teacher_term import TEACHER_GROUP, teacher_loss, teacher_weight
from decentral.config import load_config
from decentral.errors import UserError
from decentral.runners.train_runner import DecentralRunner

E, T = 2, 32
TINY = [f"env.num_envs={E}", f"ppo.num_steps_per_env={T}", "ppo.num_mini_batches=2", "run.progress=false",
        "ppo.num_learning_epochs=2", "run.eval_interval=0", "schedule.phases=[{start_iteration: 0, learn: [all]}]"]


def _runner(*overrides: str) -> DecentralRunner:
    runner = DecentralRunner(load_config(None, TINY + list(overrides)), run_dir=None)
    runner.apply_phase(0)
    runner.alg.train_mode()
    return runner


def test_the_labels_are_the_scripted_walkers_own_actions_across_a_reset():
    """Seed 1: gymnasium's heuristic falls after 177 steps; the env resets and its teacher starts again."""
    runner = _runner("ppo.teacher_coef=1.0", "run.seed=1")
    env = runner.env
    obs = env.get_observations()  # the runner reset the envs with seeds 1 and 2 (once: a Box2D world's physics
    # depends on its history, so the replay resets its walkers exactly as often)
    theirs = [BipedalWalker() for _ in range(E)]
    heuristics = [BipedalWalkerHeuristics() for _ in range(E)]
    gym_obs = [w.reset(seed=1 + j)[0] for j, w in enumerate(theirs)]
    resets = 0
    for step in range(260):
        labels = obs[TEACHER_GROUP].numpy()
        for j in range(E):
            expected = np.asarray(heuristics[j].step_heuristic(gym_obs[j]), dtype=np.float32)
            np.testing.assert_array_equal(labels[j], expected, err_msg=f"step {step}, env {j}")
        obs, _, dones, _ = env.step(torch.as_tensor(labels))
        for j in range(E):
            gym_obs[j], _, terminated, _, _ = theirs[j].step(labels[j])
            assert bool(dones[j]) == terminated
            if terminated:  # the training env starts the env's next episode: so does the replay
                resets += 1
                gym_obs[j] = theirs[j].reset()[0]
                heuristics[j] = BipedalWalkerHeuristics()
    assert resets >= 1
    env.close()


@pytest.mark.parametrize("chunk", [8, 0])
def test_at_weight_zero_the_labels_change_nothing(chunk):
    runners = []
    for extra in ([], ["ppo.teacher_coef=1.0"]):
        runner = _runner(f"ppo.bptt_chunk_length={chunk}", *extra)  # seeds torch: build each just before its use
        runner.losses = runner.rollout_and_update(runner.env.get_observations())[1]
        runners.append(runner)
    plain, labelled = runners
    assert labelled.alg.teacher_weight == 0.0  # set by the training loop only
    for (name, a), b in zip(plain.alg.actor.state_dict().items(), labelled.alg.actor.state_dict().values()):
        assert torch.equal(a, b), name
    assert "teacher" not in plain.losses and labelled.losses["teacher"] > 0.0  # logged, not applied


def test_the_term_pulls_the_mean_toward_the_labels():
    losses = {}
    for weight in (0.0, 20.0):  # the same rollout (the same seeds); 40 optimiser steps on it
        runner = _runner("ppo.teacher_coef=1.0", "ppo.num_learning_epochs=20", "ppo.learning_rate=3e-3")
        runner.alg.teacher_weight = weight
        losses[weight] = runner.rollout_and_update(runner.env.get_observations())[1]["teacher"]
    assert losses[20.0] < 0.8 * losses[0.0]  # the mean over the update's mini-batches


def test_the_weight_decays_linearly_to_zero():
    assert teacher_weight(2.0, 100, 0) == 2.0
    assert teacher_weight(2.0, 100, 25) == 1.5
    assert teacher_weight(2.0, 100, 100) == 0.0 and teacher_weight(2.0, 100, 10**6) == 0.0
    assert teacher_weight(0.0, 100, 0) == 0.0


def test_the_error_saturates_where_the_walker_clips():
    labels = torch.tensor([[1.0, -1.0, 0.5, 0.0]])
    assert teacher_loss(torch.tensor([[1.7, -3.0, 0.5, 0.0]]), labels) == 0.0  # beyond +-1 labels: the same action
    assert teacher_loss(torch.tensor([[0.5, -1.0, 0.5, 0.2]]), labels) == pytest.approx((0.25 + 0.04) / 4)
    with pytest.raises(ValueError, match="teacher labels"):
        teacher_loss(torch.zeros(2, 4), labels)


@pytest.mark.parametrize("override, message", [
    ("brain.controller=mlp", "needs a per-joint controller"),
    ("ppo.teacher_coef=-1", "ppo.teacher_coef"),
])
def test_a_config_it_cannot_serve_is_refused(override, message):
    extra = ["ppo.teacher_coef=1.0"] if "controller" in override else []
    with pytest.raises(UserError, match=message):
        load_config(None, extra + [override])
