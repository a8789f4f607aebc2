"""Truncated BPTT (`ppo.bptt_chunk_length`) and the rollout/update agreement of the recurrent actor.

- chunks covering the whole rollout give exactly rsl_rl's recurrent mini-batches (and so the same values and
  gradients);
- shorter chunks start from exactly the hidden state the rollout had at their first step;
- before any optimiser step, every agent's PPO ratio on the first mini-batch is 1 (rollout and update agree),
  with chunking off and on, under both hidden-state initialisations.
"""

from __future__ import annotations

import pytest
import torch
from rsl_rl.utils import unpad_trajectories

from decentral.config import load_config
from decentral.runners.train_runner import DecentralRunner

E, T = 4, 16
TINY = [f"env.num_envs={E}", f"ppo.num_steps_per_env={T}", "ppo.num_mini_batches=2", "run.progress=false",
        "ppo.num_learning_epochs=1"]


def collect(*overrides: str) -> DecentralRunner:
    """A runner whose storage holds one rollout (returns computed, no update yet); the actor's states recorded."""
    runner = DecentralRunner(load_config(None, TINY + list(overrides)), run_dir=None)
    runner.apply_phase(10**6)  # the last phase: every agent learns
    runner.rollout_states = []
    obs = runner.env.get_observations()
    runner.alg.train_mode()
    with torch.inference_mode():
        for _ in range(T):
            if runner.alg.actor.get_hidden_state() is not None:  # the state step t starts from (t >= 1)
                runner.rollout_states.append(runner.alg.actor.get_hidden_state()[0].clone())
            actions = runner.alg.act(obs)
            obs, rewards, dones, extras = runner.env.step(actions)
            runner.alg.process_env_step(obs, rewards, dones, extras)
        runner.alg.compute_returns(obs)
    return runner


def _assert_batches_equal(a, b) -> None:
    for name in ("actions", "values", "advantages", "returns", "old_actions_log_prob", "masks"):
        assert torch.equal(getattr(a, name), getattr(b, name)), name
    for p, q in zip(a.old_distribution_params, b.old_distribution_params):
        assert torch.equal(p, q)
    for key in a.observations.keys():
        assert torch.equal(a.observations[key], b.observations[key]), key
    assert torch.equal(a.hidden_states[0], b.hidden_states[0])


def test_a_chunk_of_the_whole_rollout_is_rsl_rls_recurrent_mini_batch():
    runner = collect("brain.hidden_init=normal")
    storage = runner.alg.storage
    ours = list(storage.chunked_mini_batch_generator(T, 2, 1))
    theirs = list(super(type(storage), storage).recurrent_mini_batch_generator(2, 1))
    assert len(ours) == len(theirs) == 2
    for a, b in zip(ours, theirs):
        _assert_batches_equal(a, b)
    # Same batches, so the same sequence pass: values and gradients of the actor agree bit for bit.
    actor = runner.alg.actor
    grads = []
    for batch in (ours[0], theirs[0]):
        actor.zero_grad()
        mean = actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0])
        mean.sum().backward()
        grads.append([p.grad.clone() for p in actor.parameters() if p.grad is not None])
    assert all(torch.equal(g, h) for g, h in zip(*grads)) and grads[0]


@pytest.mark.parametrize("chunk", [4, 8])
def test_chunk_batches_carry_their_observations_unpadded_for_the_critic(chunk):
    runner = collect()
    storage = runner.alg.storage
    batches = list(storage.chunked_mini_batch_generator(chunk, 2, 2))
    assert len(batches) == 4 and batches[2] is batches[0]  # sliced once, the same in every epoch
    critic = runner.alg.critic
    for batch in batches[:2]:
        unpadded = unpad_trajectories(batch.observations, batch.masks)
        for key in unpadded.keys():
            assert torch.equal(batch.step_observations[key], unpadded[key]), key
        with torch.no_grad():  # what VectorPPO's update gives the critic, against rsl_rl's padded path
            torch.testing.assert_close(critic(batch.step_observations),
                                       critic(batch.observations, masks=batch.masks), rtol=0, atol=1e-6)


@pytest.mark.parametrize("chunk", [4, 8])
def test_each_chunk_starts_from_the_hidden_state_stored_in_the_rollout(chunk):
    runner = collect("brain.hidden_init=normal", f"ppo.bptt_chunk_length={chunk}")
    storage = runner.alg.storage
    saved = storage.saved_hidden_state_a[0][:, 0]  # (T, E, H): the state before each rollout step
    # The stored states are the rollout's own: step 0 holds the drawn N(0, 1) state, not zeros.
    assert saved[0].abs().sum() > 0
    assert torch.equal(saved[1:], torch.stack(runner.rollout_states[:T - 1]))
    dones = storage.dones[:, :, 0].bool()
    batches = list(storage.chunked_mini_batch_generator(chunk, 2, 1))
    # Expected starts, in the generator's order: env-major chunks, split further at episode ends.
    expected = []
    for env in range(E):
        for t in range(T):
            if t % chunk == 0 or dones[t - 1, env]:
                expected.append(saved[t, env])
    got = torch.cat([b.hidden_states[0][0] for b in batches])
    assert torch.equal(got, torch.stack(expected))
    assert max(b.observations.shape[0] for b in batches) == chunk


@pytest.mark.parametrize("hidden_init", ["zeros", "normal"])
@pytest.mark.parametrize("chunk", [0, 4])
def test_first_update_ratio_is_one_for_every_agent(hidden_init, chunk):
    runner = collect(f"brain.hidden_init={hidden_init}", f"ppo.bptt_chunk_length={chunk}")
    alg = runner.alg
    batch = next(alg.storage.recurrent_mini_batch_generator(2, 1))
    with torch.no_grad():
        alg.actor(batch.observations, masks=batch.masks, hidden_state=batch.hidden_states[0], stochastic_output=True)
        log_ratio = alg.per_agent_log_prob(batch.actions) - batch.old_actions_log_prob
    assert log_ratio.shape[-1] == 4
    torch.testing.assert_close(log_ratio, torch.zeros_like(log_ratio), atol=1e-5, rtol=0)


def test_chunk_length_must_divide_the_rollout():
    from decentral.errors import UserError

    with pytest.raises(UserError, match="bptt_chunk_length"):
        load_config(None, TINY + ["ppo.bptt_chunk_length=5"])
