"""The training-recipe knobs of issue 46 each do what their config key says: return normalisation, the linear
schedules of the learning rate, clip range and action std, the std floor and log-std, and the training-only fall
reward (for the per-joint controller and the MLP baseline alike)."""

from __future__ import annotations

import copy
import shutil

import numpy as np
import pandas as pd
import pytest
import torch

from decentral.adapters.rsl_vec_env import JointWalkerRslEnv
from decentral.algorithms import VectorPPO
from decentral.algorithms.annealing import Annealing, linear
from decentral.algorithms.baseline_ppo import BaselinePPO
from decentral.algorithms.return_normalization import ReturnNormalizer
from decentral.config import Config, load_config
from decentral.errors import UserError
from decentral.storage import VectorRolloutStorage
from envs.joint_walker import JointWalkerVecEnv, RewardWeights
from rsl_rl.storage import RolloutStorage

from tests.algorithms.test_vector_ppo import E, PPO_KWARGS, T, fill, make_models, rollout_data

# -- return normalisation ----------------------------------------------------------------------------------------


def test_return_normalizer_divides_by_the_running_std_of_the_discounted_return():
    g = torch.Generator().manual_seed(0)
    rewards = torch.randn(50, 3, 2, generator=g) * torch.tensor([1.0, 30.0])  # column 1 is 30x larger
    dones = torch.rand(50, 3, generator=g) < 0.1
    norm = ReturnNormalizer(3, 2, gamma=0.9, clip=1e9)
    returns, seen = torch.zeros(3, 2, dtype=torch.float64), []
    for t in range(50):
        scaled = norm(rewards[t], dones[t])
        returns = returns * 0.9 + rewards[t].double()
        seen.append(returns.clone())
        # The reference: the variance of every discounted return so far (SB3's pseudo-count 1e-4 at var 1, mean 0).
        stacked = torch.cat(seen)
        n = stacked.shape[0]
        mean = stacked.sum(0) / (n + 1e-4)
        var = (1e-4 * (1 + mean**2) + ((stacked - mean) ** 2).sum(0)) / (n + 1e-4)
        torch.testing.assert_close(scaled.double(), rewards[t].double() / torch.sqrt(var + 1e-8), rtol=1e-5, atol=1e-6)
        returns[dones[t]] = 0.0
    # Each column gets its own scale: the 30x column is not 30x larger once scaled.
    ratio = float(norm.std[1] / norm.std[0])
    assert 10 < ratio < 90
    assert float(scaled.abs().max()) < 10


def test_return_normalizer_clips_the_scaled_rewards():
    norm = ReturnNormalizer(1, 1, gamma=0.99, clip=0.5)
    out = norm(torch.tensor([[1000.0]]), torch.tensor([False]))
    assert float(out) == pytest.approx(0.5)


def test_vector_ppo_stores_scaled_rewards_and_bootstraps_in_scaled_units():
    obs, actor, critic = make_models(num_actions=2, num_values=2)
    plain = VectorPPO(copy.deepcopy(actor), copy.deepcopy(critic), VectorRolloutStorage(E, T, obs, [2], 2),
                      agent_of_action=[0, 1], **PPO_KWARGS)
    scaled = VectorPPO(copy.deepcopy(actor), copy.deepcopy(critic), VectorRolloutStorage(E, T, obs, [2], 2),
                       agent_of_action=[0, 1], return_normalization=True, **PPO_KWARGS)
    observations, rewards, dones, _ = rollout_data(2)
    no_time_outs = torch.zeros(T, E)
    fill(plain, rewards, dones, no_time_outs, observations)
    fill(scaled, rewards, dones, no_time_outs, observations)
    # Replay the normaliser over the same rewards: the stored rewards are its outputs, the plain run's the raw ones.
    replay = ReturnNormalizer(E, 2, gamma=plain.gamma)
    expected = torch.stack([replay(rewards[t], dones[t]) for t in range(T)])
    torch.testing.assert_close(plain.storage.rewards, rewards)
    torch.testing.assert_close(scaled.storage.rewards, expected)
    assert not torch.allclose(scaled.storage.rewards, rewards)
    # A time-out adds gamma * V(final) after the scaling (V is in scaled units), not scaled with the reward.
    with_time_out = VectorPPO(copy.deepcopy(actor), copy.deepcopy(critic), VectorRolloutStorage(E, T, obs, [2], 2),
                              agent_of_action=[0, 1], return_normalization=True, **PPO_KWARGS)
    time_outs = torch.zeros(T, E)
    time_outs[0, 0] = 1.0
    fill(with_time_out, rewards, dones, time_outs, observations)
    with torch.inference_mode():
        bonus = with_time_out.gamma * with_time_out.critic(observations[0])[0]  # fill's final state is s_t
    torch.testing.assert_close(with_time_out.storage.rewards[0, 0], expected[0, 0] + bonus, rtol=1e-5, atol=1e-5)


def test_return_normalizer_statistics_travel_in_the_checkpoint():
    obs, actor, critic = make_models(num_actions=2, num_values=2)
    alg = VectorPPO(actor, critic, VectorRolloutStorage(E, T, obs, [2], 2), agent_of_action=[0, 1],
                    return_normalization=True, **PPO_KWARGS)
    observations, rewards, dones, time_outs = rollout_data(2)
    fill(alg, rewards, dones, time_outs, observations)
    saved = alg.save()
    assert "return_normalizer" in saved
    obs, actor2, critic2 = make_models(num_actions=2, num_values=2)
    other = VectorPPO(actor2, critic2, VectorRolloutStorage(E, T, obs, [2], 2), agent_of_action=[0, 1],
                      return_normalization=True, **PPO_KWARGS)
    assert not torch.equal(other.return_normalizer.var, alg.return_normalizer.var)
    other.load(saved, load_cfg=None, strict=True)
    torch.testing.assert_close(other.return_normalizer.var, alg.return_normalizer.var)
    assert other.return_normalizer.count == alg.return_normalizer.count
    # A checkpoint trained without it cannot silently start the statistics afresh.
    del saved["return_normalizer"]
    with pytest.raises(KeyError, match="return_normalizer"):
        other.load(saved, load_cfg=None, strict=True)


def test_baseline_ppo_normalises_its_one_reward_column():
    obs, actor, critic = make_models(num_actions=3, num_values=1)
    alg = BaselinePPO(actor, critic, RolloutStorage("rl", E, T, obs, [3]), return_normalization=True, **PPO_KWARGS)
    observations, rewards, dones, time_outs = rollout_data(1)
    fill(alg, rewards[..., 0] * 50, dones, torch.zeros(T, E), observations)
    replay = ReturnNormalizer(E, 1, gamma=alg.gamma)
    expected = torch.stack([replay(rewards[t] * 50, dones[t]) for t in range(T)])
    torch.testing.assert_close(alg.storage.rewards, expected)


# -- linear schedules ------------------------------------------------------------------------------------------------


def test_linear_runs_from_start_toward_end():
    assert linear(3e-4, 0.0, 0, 100) == 3e-4
    assert linear(3e-4, 0.0, 50, 100) == pytest.approx(1.5e-4)
    assert linear(0.2, 0.05, 99, 100) == pytest.approx(0.2 - 0.15 * 0.99)
    assert linear(0.2, 0.05, 200, 100) == pytest.approx(0.05)  # past the budget (a longer resume): the end


def test_annealing_sets_learning_rate_clip_and_std():
    config = Config()
    config.ppo.schedule, config.ppo.clip_schedule, config.ppo.noise_std_schedule = "linear", "linear", "linear"
    config.ppo.learning_rate_final, config.ppo.clip_param_final, config.ppo.noise_std_final = 1e-4, 0.1, 0.1
    obs, actor, critic = make_models(num_actions=2, num_values=2)
    alg = VectorPPO(actor, critic, VectorRolloutStorage(E, T, obs, [2], 2), agent_of_action=[0, 1], **PPO_KWARGS)
    Annealing.from_config(config.ppo).apply(alg, 50, 100)
    assert alg.learning_rate == pytest.approx(2e-4)
    assert all(group["lr"] == pytest.approx(2e-4) for group in alg.optimizer.param_groups)
    assert alg.clip_param == pytest.approx(0.15)
    torch.testing.assert_close(alg.actor.distribution.std_param, torch.full((2,), 0.3))
    assert not Annealing.from_config(Config().ppo).any


# -- the fall reward ---------------------------------------------------------------------------------------------------


def _rollout(fall_reward: float, multi_agent: bool, steps: int = 400):
    vec = JointWalkerVecEnv(num_envs=4, seed=3, reward_weights={"hip_0": RewardWeights(native=0.5)})
    env = JointWalkerRslEnv(vec, multi_agent=multi_agent, fall_reward=fall_reward)
    env.set_learning(np.ones(4, bool))
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    rewards, falls = [], 0
    for _ in range(steps):
        _, reward, _, _ = env.step(torch.as_tensor(rng.uniform(-1, 1, (4, 4)), dtype=torch.float32))
        rewards.append(reward.numpy().reshape(4, -1).copy())
    returns = env.pop_episode_stats()["returns"]
    env.close()
    return np.stack(rewards), returns


@pytest.mark.parametrize("multi_agent", [True, False])
def test_fall_reward_replaces_the_minus_100_in_training_only(multi_agent):
    native, native_returns = _rollout(-100.0, multi_agent)
    soft, soft_returns = _rollout(-10.0, multi_agent)
    changed = np.argwhere(np.abs(soft - native).max(-1) > 1e-3)  # (step, env) of every fall
    assert len(changed) >= 1, "no episode fell in the rollout: the test saw nothing"
    assert native_returns == soft_returns  # logged (native) returns are unchanged
    weights = np.array([0.5, 1.0, 1.0, 1.0]) if multi_agent else np.array([1.0])
    for step, env in changed:
        np.testing.assert_allclose(soft[step, env] - native[step, env], 90.0 * weights, rtol=1e-5)


# -- the action std ----------------------------------------------------------------------------------------------------


def test_std_floor_and_log_std_reach_the_actor():
    from decentral.assembly.parts import assemble

    config = load_config(None, ["ppo.noise_std_type=log", "ppo.min_noise_std=0.2"])
    actor = assemble(config).build_actor()
    assert hasattr(actor.distribution, "log_std_param")
    with torch.no_grad():
        actor.distribution.log_std_param.fill_(float(np.log(0.01)))  # far below the floor
    actor.distribution.update(torch.zeros(1, 4))
    assert float(actor.distribution.std.detach().min()) == pytest.approx(0.2)
    linear_std = assemble(load_config(None, ["ppo.noise_std_schedule=linear"])).build_actor()
    assert not linear_std.distribution.std_param.requires_grad  # set by the schedule, not learned


@pytest.mark.parametrize("sets, key", [
    (["ppo.clip_schedule=linear", "ppo.clip_param_final=0.5"], "clip_param_final"),
    (["ppo.schedule=linear", "ppo.learning_rate_final=0.1"], "learning_rate_final"),
    (["ppo.min_noise_std=0.6"], "min_noise_std"),
    (["ppo.noise_std_schedule=linear", "ppo.min_noise_std=0.1"], "min_noise_std"),
    (["ppo.return_clip=0"], "return_clip"),
    (["ppo.train_fall_reward=nan"], "train_fall_reward"),
])
def test_knob_values_are_checked(sets, key):
    with pytest.raises(UserError, match=key):
        load_config(None, sets)


# -- in a run ------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("config", ["configs/default.yaml", "configs/mlp_baseline.yaml"])
def test_a_run_logs_the_knobs_and_resumes_on_the_same_line(tmp_path, config):
    from tests.conftest import run_cli

    sets = ["run.iterations=4", "env.num_envs=2", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=2",
            "run.eval_interval=0", "run.export=false", "run.save_interval=2", "ppo.return_normalization=true",
            "ppo.schedule=linear", "ppo.clip_schedule=linear", "ppo.clip_param_final=0.1",
            "ppo.noise_std_schedule=linear", "ppo.train_fall_reward=-20"]
    args = [a for s in sets for a in ("--set", s)]
    whole = run_cli("train", "--config", config, "--run-dir", str(tmp_path / "whole"), *args)
    assert whole.returncode == 0, whole.stderr
    metrics = pd.read_csv(tmp_path / "whole" / "metrics.csv")
    np.testing.assert_allclose(metrics["learning_rate"], [3e-4 * (1 - i / 4) for i in range(4)], rtol=1e-5)
    np.testing.assert_allclose(metrics["clip_param"], [0.2 - 0.1 * i / 4 for i in range(4)], rtol=1e-5)
    np.testing.assert_allclose(metrics["action_std"], [0.5 - 0.4 * i / 4 for i in range(4)], rtol=1e-5)
    assert (metrics["return_std"] > 0).all()
    # Killed after the checkpoint of iteration 2 and resumed: the same schedule values (a function of the iteration
    # and the run's budget), the normaliser's statistics carried on from the checkpoint.
    part = tmp_path / "part"
    shutil.copytree(tmp_path / "whole", part)
    (part / "checkpoints" / "model_4.pt").unlink()
    resumed = run_cli("train", "--config", config, "--run-dir", str(part), *args, "--resume")
    assert resumed.returncode == 0, resumed.stderr
    again = pd.read_csv(part / "metrics.csv")
    for column in ("learning_rate", "clip_param", "action_std"):
        np.testing.assert_allclose(again[column], metrics[column], rtol=1e-5)
    at_2 = torch.load(tmp_path / "whole" / "checkpoints" / "model_2.pt", weights_only=False)
    at_4 = torch.load(part / "checkpoints" / "model_4.pt", weights_only=False)
    assert at_4["algorithm"]["return_normalizer"]["count"] > at_2["algorithm"]["return_normalizer"]["count"] > 2 * 16
