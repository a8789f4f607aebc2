"""Vector-reward PPO reduces to rsl_rl's PPO with one agent, and keeps agents' losses separate otherwise."""

from __future__ import annotations

import copy

import pytest
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict

from decentral.algorithms import VectorPPO
from decentral.storage import VectorRolloutStorage

E, T, OBS = 8, 16, 6
PPO_KWARGS = dict(num_learning_epochs=2, num_mini_batches=2, learning_rate=1e-3, schedule="fixed", entropy_coef=0.01)


def make_models(num_actions: int, num_values: int):
    obs = TensorDict({"state": torch.zeros(E, OBS)}, batch_size=[E])
    groups = {"actor": ["state"], "critic": ["state"]}
    torch.manual_seed(0)
    actor = MLPModel(obs, groups, "actor", num_actions, hidden_dims=[16], obs_normalization=True,
                     distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.7})
    critic = MLPModel(obs, groups, "critic", num_values, hidden_dims=[16], obs_normalization=True)
    return obs, actor, critic


def fill(alg, rewards, dones, time_outs, observations, final_states=None):
    final_states = observations if final_states is None else final_states
    for t in range(T):
        torch.manual_seed(100 + t)  # same sampled actions for both algorithms
        with torch.inference_mode():
            alg.act(observations[t])
            # final_state = the state before the step makes V(final) = V(s_t), rsl_rl's own bootstrap, so the
            # two algorithms stay comparable; test_time_outs_bootstrap_from_final_state checks the real use.
            alg.process_env_step(observations[t + 1], rewards[t], dones[t],
                                 {"time_outs": time_outs[t], "final_state": final_states[t]})
    with torch.inference_mode():
        alg.compute_returns(observations[T])


def rollout_data(num_agents: int):
    g = torch.Generator().manual_seed(1)
    observations = [TensorDict({"state": torch.randn(E, OBS, generator=g)}, batch_size=[E]) for _ in range(T + 1)]
    rewards = torch.randn(T, E, num_agents, generator=g)
    dones = (torch.rand(T, E, generator=g) < 0.1).long()
    time_outs = ((torch.rand(T, E, generator=g) < 0.5) & dones.bool()).float()
    return observations, rewards, dones, time_outs


def test_one_agent_matches_rsl_rl_ppo():
    obs, actor, critic = make_models(num_actions=3, num_values=1)
    ref = PPO(copy.deepcopy(actor), copy.deepcopy(critic), RolloutStorage("rl", E, T, obs, [3]), **PPO_KWARGS)
    vec = VectorPPO(copy.deepcopy(actor), copy.deepcopy(critic), VectorRolloutStorage(E, T, obs, [3], 1),
                    agent_of_action=[0, 0, 0], **PPO_KWARGS)
    observations, rewards, dones, time_outs = rollout_data(1)
    fill(ref, rewards[..., 0], dones, time_outs, observations)
    fill(vec, rewards, dones, time_outs, observations)
    torch.testing.assert_close(vec.storage.advantages, ref.storage.advantages)
    torch.testing.assert_close(vec.storage.returns, ref.storage.returns)

    torch.manual_seed(7)
    ref_losses = ref.update()
    torch.manual_seed(7)
    vec_losses = vec.update()
    for key in ("value", "surrogate", "entropy"):
        assert vec_losses[key] == pytest.approx(ref_losses[key], rel=1e-5, abs=1e-7), key
    for p_ref, p_vec in zip(ref.actor.parameters(), vec.actor.parameters()):
        torch.testing.assert_close(p_vec, p_ref)
    for p_ref, p_vec in zip(ref.critic.parameters(), vec.critic.parameters()):
        torch.testing.assert_close(p_vec, p_ref)


def test_per_agent_returns_use_each_agents_own_reward():
    obs, actor, critic = make_models(num_actions=2, num_values=2)
    vec = VectorPPO(actor, critic, VectorRolloutStorage(E, T, obs, [2], 2), agent_of_action=[0, 1], **PPO_KWARGS)
    observations, rewards, dones, time_outs = rollout_data(2)
    rewards[..., 1] = 0.0  # agent 1 never gets any reward
    fill(vec, rewards, dones, time_outs, observations)
    st = vec.storage
    assert st.rewards.shape == (T, E, 2) and st.advantages.shape == (T, E, 2)
    # Agent 1's return is only its bootstrapped values; agent 0's carries its rewards.
    assert not torch.allclose(st.returns[..., 0], st.returns[..., 1])
    per_agent_mean = st.advantages.reshape(-1, 2).mean(0)
    torch.testing.assert_close(per_agent_mean, torch.zeros(2), atol=1e-5, rtol=0)


def make_per_agent_models():
    """Two agents, one observation group each, with the project's per-agent MLP actor (the schedule freezes it)."""
    from decentral.models.joint_mlp_actor import JointMLPActor

    obs = TensorDict({"a0": torch.zeros(E, OBS), "a1": torch.zeros(E, OBS), "state": torch.zeros(E, OBS)},
                     batch_size=[E])
    torch.manual_seed(0)
    actor = JointMLPActor(obs, {"actor": ["a0", "a1"]}, "actor", 2,
                          controller={"agents": ["a0", "a1"], "hidden_dims": {"a0": [8], "a1": [8]}},
                          distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.7})
    critic = MLPModel(obs, {"actor": ["a0", "a1"], "critic": ["state"]}, "critic", 2, hidden_dims=[16])
    return obs, actor, critic


def test_frozen_agent_has_no_surrogate_and_no_std_update():
    obs, actor, critic = make_per_agent_models()
    vec = VectorPPO(actor, critic, VectorRolloutStorage(E, T, obs, [2], 2), agent_of_action=[0, 1], **PPO_KWARGS)
    vec.learning = torch.tensor([True, False])
    g = torch.Generator().manual_seed(1)
    observations = [TensorDict({k: torch.randn(E, OBS, generator=g) for k in ("a0", "a1", "state")}, batch_size=[E])
                    for _ in range(T + 1)]
    _, rewards, dones, time_outs = rollout_data(2)
    fill(vec, rewards, dones, time_outs, observations)
    std_before = vec.actor.distribution.std_param.detach().clone()
    losses = vec.update()
    std_after = vec.actor.distribution.std_param.detach()
    assert std_after[1] == std_before[1]  # the frozen agent's exploration noise is untouched
    assert std_after[0] != std_before[0]
    assert losses["surrogate_agent_1"] != 0.0  # measured, but not part of the loss


def test_freezing_an_agent_of_a_plain_rsl_rl_actor_is_refused():
    obs, actor, critic = make_models(num_actions=2, num_values=2)
    vec = VectorPPO(actor, critic, VectorRolloutStorage(E, T, obs, [2], 2), agent_of_action=[0, 1], **PPO_KWARGS)
    vec.learning = torch.tensor([True, False])
    observations, rewards, dones, time_outs = rollout_data(2)
    fill(vec, rewards, dones, time_outs, observations)
    with pytest.raises(ValueError, match="per-agent actor"):
        vec.update()


def test_time_outs_bootstrap_from_the_critics_value_of_the_final_state():
    obs, actor, critic = make_models(num_actions=2, num_values=2)
    vec = VectorPPO(actor, critic, VectorRolloutStorage(E, T, obs, [2], 2), agent_of_action=[0, 1], **PPO_KWARGS)
    observations, rewards, dones, time_outs = rollout_data(2)
    g = torch.Generator().manual_seed(5)
    finals = [TensorDict({"state": torch.randn(E, OBS, generator=g)}, batch_size=[E]) for _ in range(T)]
    fill(vec, rewards, dones, time_outs, observations, final_states=finals)
    assert time_outs.sum() > 0
    with torch.no_grad():
        expected = torch.stack([rewards[t] + vec.gamma * vec.critic(finals[t]) * time_outs[t].unsqueeze(-1)
                                for t in range(T)])
    torch.testing.assert_close(vec.storage.rewards, expected)
    # ... and not from V(s_t), rsl_rl's approximation.
    with torch.no_grad():
        approx = torch.stack([rewards[t] + vec.gamma * vec.critic(observations[t]) * time_outs[t].unsqueeze(-1)
                              for t in range(T)])
    assert not torch.allclose(vec.storage.rewards, approx)
