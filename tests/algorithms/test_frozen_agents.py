"""A frozen agent (reward schedule) is bit-for-bit unchanged by updates: parameters, shared entries, buffers.

The knees learn in iteration 0 (so Adam has momentum for their std and delayed edges), then are frozen.
"""

from __future__ import annotations

import torch

from decentral.config import load_config
from decentral.runners.train_runner import DecentralRunner

TINY = ["env.num_envs=4", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=2", "ppo.num_learning_epochs=2",
        "run.progress=false", "ppo.learning_rate=1e-2"]
PHASES = "schedule.phases=[{start_iteration: 0, learn: [all]}, {start_iteration: 1, learn: [hip]}]"


def knee_state(actor) -> dict[str, torch.Tensor]:
    """Everything that belongs to the knee agents, as copies."""
    out = {}
    for agent in (1, 3):  # knee_0, knee_1
        for i, p in enumerate(actor.agent_parameters(agent)):
            out[f"{agent}.param{i}"] = p.detach().clone()
        for i, (p, mask) in enumerate(actor.agent_parameter_entries(agent)):
            out[f"{agent}.entry{i}"] = p.detach()[mask].clone()
        for i, b in enumerate(actor.agent_buffers(agent)):
            out[f"{agent}.buffer{i}"] = b.detach().clone()
    return out


def run_iterations(overrides: list[str]) -> DecentralRunner:
    runner = DecentralRunner(load_config(None, TINY + [PHASES] + overrides), run_dir=None)
    obs = runner.env.get_observations()
    runner.alg.train_mode()
    runner.apply_phase(0)
    actor = runner.alg.actor
    before_learning = knee_state(actor)
    obs, *_ = runner.rollout_and_update(obs)
    after_learning = knee_state(actor)
    # Iteration 0 really moved the knees (otherwise the frozen check below would prove nothing).
    assert any(not torch.equal(before_learning[k], after_learning[k]) for k in before_learning if ".entry" in k)
    assert any(not torch.equal(before_learning[k], after_learning[k]) for k in before_learning if ".buffer" in k)
    for iteration in (1, 2):
        runner.apply_phase(iteration)
        obs, *_ = runner.rollout_and_update(obs)
    frozen = knee_state(actor)
    assert frozen.keys() == after_learning.keys()
    changed = [k for k in frozen if not torch.equal(frozen[k], after_learning[k])]
    assert not changed, f"frozen knees changed: {changed}"
    return runner


def test_frozen_agents_are_unchanged_with_coordination():
    runner = run_iterations([])
    assert runner.alg.actor.agent_parameter_entries(1)[1][1].any()  # delayed edges into knee_0 were checked


def test_frozen_agents_are_unchanged_per_joint_mlp():
    run_iterations(["brain.controller=mlp_per_joint"])


def test_the_first_update_after_unfreezing_moves_shared_entries_like_a_fresh_adam():
    # One optimiser step per update and plain SGD-sized steps to compare: a fresh Adam's first step moves every
    # entry with a gradient by exactly one learning rate (m_hat = g, v_hat = g^2). The knees are frozen for 6
    # updates (their std entries and the delayed edges into them have zero moments while the tensors' step
    # counter reaches 6), then learn.
    lr = 1e-3
    overrides = ["env.num_envs=2", "ppo.num_steps_per_env=8", "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1",
                 "run.progress=false", f"ppo.learning_rate={lr}", "ppo.bptt_chunk_length=0",
                 "brain.coordination=connectome",
                 "schedule.phases=[{start_iteration: 0, learn: [hip]}, {start_iteration: 6, learn: [all]}]"]
    runner = DecentralRunner(load_config(None, overrides), run_dir=None)
    obs = runner.env.get_observations()
    runner.alg.train_mode()
    actor = runner.alg.actor
    for iteration in range(6):
        runner.apply_phase(iteration)
        obs, *_ = runner.rollout_and_update(obs)
    runner.apply_phase(6)
    entries = [(p, mask) for agent in (1, 3) for p, mask in actor.agent_parameter_entries(agent) if mask.any()]
    assert len(entries) == 4  # std entry and delayed edges into each knee network
    before = [p.detach()[mask].clone() for p, mask in entries]
    hips_before = [p.detach()[mask].clone() for agent in (0, 2) for p, mask in actor.agent_parameter_entries(agent)]
    obs, *_ = runner.rollout_and_update(obs)
    moves = torch.cat([(p.detach()[mask] - b).abs() for (p, mask), b in zip(entries, before)])
    # A fresh Adam's first step is lr * |g| / (|g| + eps): one learning rate unless the gradient is ~eps.
    grads = torch.cat([p.grad[mask].abs() for p, mask in entries])  # the (clipped) gradient of that one step
    assert int((grads > 1e-6).sum()) >= 4
    torch.testing.assert_close(moves, lr * grads / (grads + 1e-8), rtol=1e-3, atol=1e-10)
    # The hips kept learning throughout: their entries move by Adam's usual (tensor-step) rule, at most ~lr.
    hips_after = [p.detach()[mask] for agent in (0, 2) for p, mask in actor.agent_parameter_entries(agent)]
    assert max(float((a - b).abs().max()) for a, b in zip(hips_after, hips_before)) <= 1.5 * lr


def test_per_entry_adam_state_survives_a_checkpoint(tmp_path):
    overrides = ["env.num_envs=2", "ppo.num_steps_per_env=8", "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1",
                 "run.progress=false",
                 "schedule.phases=[{start_iteration: 0, learn: [hip]}, {start_iteration: 1, learn: [all]}]"]
    runner = DecentralRunner(load_config(None, overrides), run_dir=None)
    obs = runner.env.get_observations()
    runner.alg.train_mode()
    runner.apply_phase(0)
    runner.rollout_and_update(obs)
    std = runner.alg.actor.agent_parameter_entries(0)[0][0]
    state = runner.alg.optimizer.state[std]
    assert state["entry_step"].tolist() == [1.0, 0.0, 1.0, 0.0]  # hips took one step, the knees none
    saved = runner.alg.save()["optimizer_state_dict"]
    again = DecentralRunner(load_config(None, overrides), run_dir=None)
    again.alg.optimizer.load_state_dict(saved)
    std_again = again.alg.actor.agent_parameter_entries(0)[0][0]
    assert again.alg.optimizer.state[std_again]["entry_step"].tolist() == [1.0, 0.0, 1.0, 0.0]
