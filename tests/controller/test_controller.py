"""The decentral controller: no path between agents except the delayed coordination network; gradients."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from actor_rollout import rollout
from decentral.config import load_config
from decentral.controller import build_controller_spec, load_wiring
from decentral.controller.variants import random_same_density, rewire_degree_preserving
from decentral.models import DecentralActor
from envs.joint_walker import AGENTS, JointWalkerSpec

T, B = 12, 3


@pytest.fixture(scope="module")
def wiring():
    return load_wiring(load_config(None).connectome)


def make_actor(wiring, coordination: str) -> DecentralActor:
    config = load_config(None, [f"brain.coordination={coordination}", "brain.hidden_init=zeros"])
    spec = JointWalkerSpec(neighbourhood_k=1)
    dims = {a: spec.obs_dim(a) for a in AGENTS}
    controller = build_controller_spec(config.brain, wiring, list(AGENTS), dims)
    obs = TensorDict({a: torch.zeros(B, d) for a, d in dims.items()}, batch_size=[B])
    torch.manual_seed(0)
    actor = DecentralActor(obs, {"actor": list(AGENTS)}, "actor", len(AGENTS), controller=controller,
                           obs_normalization=False)
    return actor.eval()


def random_sequence(actor: DecentralActor, seed: int = 0) -> list[TensorDict]:
    g = torch.Generator().manual_seed(seed)
    dims = {a: actor.union.nets[k].n_inputs for k, a in enumerate(actor.agents)}
    return [TensorDict({a: torch.randn(B, d, generator=g) for a, d in dims.items()}, batch_size=[B])
            for _ in range(T)]


@pytest.mark.parametrize("agent", range(len(AGENTS)))
def test_without_coordination_an_observation_reaches_only_its_own_action(wiring, agent):
    actor = make_actor(wiring, "none")
    assert len(actor.union.nets) == len(AGENTS)
    base = random_sequence(actor)
    perturbed = [obs.clone() for obs in base]
    for obs in perturbed:  # perturb this agent's observation at every tick
        obs[AGENTS[agent]] += 1.0
    a, b = rollout(actor, base), rollout(actor, perturbed)
    others = [k for k in range(len(AGENTS)) if k != agent]
    assert torch.equal(a[..., others], b[..., others]), "another agent's action moved"
    assert (a[..., agent] - b[..., agent]).abs().max() > 1e-4, "the agent's own action did not respond"


@pytest.mark.parametrize("agent", range(len(AGENTS)))
def test_with_coordination_other_agents_respond_only_after_the_delay(wiring, agent):
    actor = make_actor(wiring, "connectome")
    assert len(actor.union.nets) == len(AGENTS) + 1
    base = random_sequence(actor, seed=1)
    t0 = 3
    perturbed = [obs.clone() for obs in base]
    perturbed[t0][AGENTS[agent]] += 2.0  # one tick only
    a, b = rollout(actor, base), rollout(actor, perturbed)
    others = [k for k in range(len(AGENTS)) if k != agent]
    # joint -> coordination and coordination -> joint each take one tick: nothing before t0 + 2.
    assert torch.equal(a[: t0 + 2][..., others], b[: t0 + 2][..., others])
    assert (a[..., agent][t0] - b[..., agent][t0]).abs().max() > 1e-4
    assert (a[t0 + 2:][..., others] - b[t0 + 2:][..., others]).abs().max() > 1e-6, \
        "the coordination network never carried the perturbation to another agent"


def test_every_agent_gets_gradient_from_its_own_advantage(wiring):
    actor = make_actor(wiring, "none").train()
    sequence = random_sequence(actor, seed=2)
    hidden = actor.union.initial_state(B)
    means = []
    for obs in sequence:
        mean, hidden = actor.tick(obs, hidden)
        means.append(mean)
    means = torch.stack(means)
    for k in range(len(AGENTS)):
        actor.zero_grad()
        advantage = torch.zeros(len(AGENTS))
        advantage[k] = 1.0
        (means * advantage).sum().backward(retain_graph=True)
        for j in range(len(AGENTS)):
            grads = [p.grad for p in actor.agent_parameters(j) if p.numel()]
            total = sum(float(g.abs().sum()) for g in grads if g is not None)
            assert (total > 0) == (j == k), (k, j, total)


def test_frozen_agent_is_untouched_and_critic_learns_every_return():
    from decentral.runners.train_runner import DecentralRunner

    config = load_config(None, ["env.num_envs=4", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=2",
                                "ppo.num_learning_epochs=1", "run.progress=false",
                                "schedule.phases=[{start_iteration: 0, learn: [hip_0, knee_0, hip_1]}]"])
    runner = DecentralRunner(config, None)
    runner.apply_phase(0)
    alg = runner.alg
    assert alg.learning.tolist() == [True, True, True, False]
    before = copy.deepcopy(alg.actor.state_dict())
    critic_before = copy.deepcopy(alg.critic.state_dict())
    obs = runner.env.get_observations()
    with torch.inference_mode():
        for _ in range(runner.cfg["num_steps_per_env"]):
            obs, rewards, dones, extras = runner.env.step(alg.act(obs))
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)

    # The critic's value head gets gradient from every agent's return.
    batch = next(alg.storage.recurrent_mini_batch_generator(2, 1))
    values = alg.critic(batch.observations, masks=batch.masks)
    head = [m for m in alg.critic.modules() if isinstance(m, torch.nn.Linear)][-1]
    for k in range(len(AGENTS)):
        alg.critic.zero_grad()
        (values[..., k] - batch.returns[..., k].clone()).pow(2).mean().backward(retain_graph=True)
        assert head.weight.grad[k].abs().sum() > 0
        others = [j for j in range(len(AGENTS)) if j != k]
        assert head.weight.grad[others].abs().sum() == 0

    alg.update()
    after = alg.actor.state_dict()
    frozen = {f"union.nets.3.{name}" for name, _ in alg.actor.union.nets[3].named_parameters()}
    for name, value in after.items():
        if name in frozen:
            assert torch.equal(value, before[name]), f"frozen agent parameter {name} changed"
    changed = [n for n in after if n.startswith("union.nets.0.") and not torch.equal(after[n], before[n])]
    assert changed, "a learning agent did not change"
    assert not all(torch.equal(critic_before[n], v) for n, v in alg.critic.state_dict().items())


def test_rewired_keeps_degrees_and_random_keeps_counts(wiring):
    adjacency = wiring.coordination.adjacency
    rewired = rewire_degree_preserving(adjacency, seed=3)
    binary, rebinary = adjacency > 0, rewired > 0
    assert np.array_equal(binary.sum(0), rebinary.sum(0)) and np.array_equal(binary.sum(1), rebinary.sum(1))
    assert not np.array_equal(binary, rebinary)
    assert not np.diag(rewired).any()
    assert sorted(adjacency[binary]) == sorted(rewired[rebinary])
    random = random_same_density(adjacency, seed=3)
    assert random.shape == adjacency.shape and (random > 0).sum() == binary.sum()
    assert not np.diag(random).any()
    assert sorted(adjacency[binary]) == sorted(random[random > 0])


def test_mlp_per_joint_matches_the_brainrnn_parameter_count():
    from decentral.controller.mlp_per_joint import mlp_parameters, mlp_per_joint_spec

    config = load_config(None, ["brain.controller=mlp_per_joint"])
    spec = JointWalkerSpec(neighbourhood_k=config.env.neighbourhood_k)
    dims = {a: spec.obs_dim(a) for a in AGENTS}
    controller = mlp_per_joint_spec(config, dims)
    for agent in AGENTS:
        budget = controller["parameter_budget"][agent]
        count = mlp_parameters(dims[agent], controller["hidden_dims"][agent])
        assert abs(count - budget) <= 0.1 * budget, (agent, count, budget)
