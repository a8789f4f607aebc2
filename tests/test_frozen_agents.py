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
