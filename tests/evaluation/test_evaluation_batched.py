"""The batched evaluation (`run_episodes`: every episode at once, one batched actor step per tick) gives the same
episodes as the one-episode path (`run_episode` in the PettingZoo env), episode by episode, on the shipped
default controller, the MLP baseline, per-joint MLPs and the bilateral controller, with bodies, drawn body ranges,
lesions, frozen agents and a random initial state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from decentral.config import load_config
from decentral.evaluation.lesions import lesioned
from decentral.assembly.policy import TrainedPolicy, load_trained_policy
from decentral.evaluation.rollout import run_episode, run_episodes, summarise
from decentral.pretrained import pretrained_run_dir
from decentral.assembly.schedule import RewardSchedule
from decentral.assembly.parts import assemble, controller_spec_for
from envs.joint_walker.body import Body

SEEDS = [7_000_000, 7_000_001, 7_000_002]
FIELDS = ("joint_angles", "joint_speeds", "actions", "hull_velocity", "hull_x", "pose_rewards", "velocity_rewards",
          "contacts")


def _fresh_policy(sets: list[str], phase: int = -1, max_cycles: int = 300, path=None) -> TrainedPolicy:
    """An untrained controller of this config (seeded weights), acting as a trained one would."""
    torch.manual_seed(3)
    config = load_config(path, sets + [f"env.max_cycles={max_cycles}"])
    spec = controller_spec_for(config)
    actor = assemble(config, spec).build_actor()
    actor.eval()
    learning = RewardSchedule.for_config(config).learning(phase % len(config.schedule.phases))
    return TrainedPolicy(config=config, actor=actor, multi_agent=spec is not None, learning=learning,
                         iteration=0, checkpoint=None)


def _shipped(max_cycles: int = 400) -> TrainedPolicy:
    policy = load_trained_policy(pretrained_run_dir("default"))
    policy.config.env.max_cycles = max_cycles  # long enough to walk and to diverge, were the paths different
    return policy


def _assert_same_episodes(policy: TrainedPolicy, bodies=None) -> list:
    one = [run_episode(policy, seed, body=None if bodies is None else bodies[i]) for i, seed in enumerate(SEEDS)]
    many = run_episodes(policy, SEEDS, bodies=bodies, batch=2)  # two batches: one of 2, one of 1
    for a, b in zip(one, many):
        assert (a.length, a.fell, a.body) == (b.length, b.fell, b.body)
        assert a.native_return == pytest.approx(b.native_return, rel=1e-9, abs=1e-9)
        for name in FIELDS:
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-9, err_msg=name)
    assert summarise(one)["returns"] == summarise(many)["returns"]
    return many


def test_the_shipped_default_controller_walks_the_same_episodes_alone_and_batched():
    episodes = _assert_same_episodes(_shipped())
    assert min(e.distance for e in episodes) > 10  # they walk: 400 steps of contacts that would amplify a difference


@pytest.mark.parametrize("sets", [["brain.controller=mlp"], ["brain.controller=mlp_per_joint"]],
                         ids=["mlp", "mlp_per_joint"])
def test_mlp_controllers_alone_and_batched(sets):
    _assert_same_episodes(_fresh_policy(sets))


def test_the_bilateral_controller_with_frozen_knees_alone_and_batched():
    policy = _fresh_policy([], phase=0, path=Path(__file__).resolve().parents[2] / "configs" / "bilateral.yaml")
    assert not policy.learning.all()  # the knees hold the reference's action, batched too
    _assert_same_episodes(policy)


def test_bodies_per_episode_and_drawn_body_ranges_alone_and_batched():
    bodies = [Body(), Body(length=(0.8, 0.8, 1.0, 1.0), friction=0.5),
              Body(obs_noise=0.05, action_delay=2, push_step=50, push_impulse=-20.0, hull_mass=1.5)]
    episodes = _assert_same_episodes(_shipped(), bodies)
    assert episodes[0].body is None and episodes[1].body["friction"] == 0.5
    drawn = _fresh_policy(["brain.controller=mlp_per_joint", "env.body.length_scale=[0.8, 1.2]",
                           "env.body.obs_noise=0.02"])
    episodes = _assert_same_episodes(drawn)
    assert len({e.body["length.upper_0"] for e in episodes}) == len(SEEDS)  # a drawn body per episode


@pytest.mark.parametrize("lesion", ["coordination_silenced", "legs_swapped", "hip_1_silenced"])
def test_lesions_alone_and_batched(lesion):
    policy = _shipped(max_cycles=250)
    with lesioned(policy, lesion):
        lesioned_episodes = _assert_same_episodes(policy)
    intact = run_episodes(policy, SEEDS)
    assert any(not np.array_equal(a.actions, b.actions) for a, b in zip(intact, lesioned_episodes))
    if lesion == "hip_1_silenced":
        assert all((e.actions[:, 2] == 0).all() for e in lesioned_episodes)


def test_a_random_initial_state_is_drawn_from_the_episode_seed():
    # brain.hidden_init: normal made "deterministic" evaluation irreproducible; the state now comes from the seed.
    policy = _fresh_policy(["brain.hidden_init=normal"], max_cycles=120)
    torch.manual_seed(0)
    first = run_episodes(policy, SEEDS)
    torch.manual_seed(1)
    again = run_episodes(policy, SEEDS)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a.actions, b.actions)
    assert not np.array_equal(first[0].actions[0], first[1].actions[0])  # a state of its own per episode
    _assert_same_episodes(policy)


def test_physics_in_worker_processes_gives_the_same_episodes():
    policy = _shipped(max_cycles=150)
    bodies = [Body(), Body(friction=0.5, obs_noise=0.02), Body(length=(0.9, 0.9, 1.0, 1.0))]
    local = run_episodes(policy, SEEDS, bodies=bodies)
    remote = run_episodes(policy, SEEDS, bodies=bodies, workers=2)
    for a, b in zip(local, remote):
        assert (a.length, a.fell, a.body, a.native_return) == (b.length, b.fell, b.body, b.native_return)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_the_standard_figures_on_known_answers():
    from decentral.evaluation.standard import standard_figures, standard_line, wilson_interval

    low, high = wilson_interval(0, 10)
    assert low == 0.0 and high == pytest.approx(0.2775, abs=1e-4)  # 0 falls in 10: up to 28%
    assert wilson_interval(0, 100)[1] == pytest.approx(0.0370, abs=1e-4)
    low, high = wilson_interval(13, 100)
    assert (low, high) == (pytest.approx(0.0776, abs=1e-4), pytest.approx(0.2098, abs=1e-4))
    figures = standard_figures([310.0] * 60 + [305.0] * 40, falls=0)
    assert figures["solved"] and figures["share_300"] == 1.0 and figures["fall_rate"] == 0.0
    assert not standard_figures([310.0] * 99, falls=0)["solved"]  # solved needs 100 episodes
    assert standard_figures([310.0] * 99 + [200.0], falls=1)["solved"]  # Gymnasium's rule: the mean (308.9) alone
    assert not standard_figures([310.0] * 50 + [280.0] * 50, falls=0)["solved"]  # a mean of 295
    summary = {"episodes": 99, "mean_return": 310.0, "falls": 0, **standard_figures([310.0] * 99, falls=0)}
    assert "solved: no (99 episodes" in standard_line(summary)
