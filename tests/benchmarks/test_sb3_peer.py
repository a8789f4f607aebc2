"""benchmarks/sb3_peer.py: the SB3 PPO peer trains (resumably) and is measured like the project's controllers, on
the same terrains. Skipped where stable-baselines3 is not installed (`pip install -e '.[peers]'`)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmark_scripts import benchmark_script

pytest.importorskip("stable_baselines3", reason="stable-baselines3 is not installed: pip install -e '.[peers]'")

SEEDS = [7_000_000, 7_000_001, 7_000_099]  # the standard evaluation's episodes 0, 1 and 99


@pytest.fixture(scope="module")
def peer():
    return benchmark_script("sb3_peer")


def _strict(text: str):
    def refuse(constant):
        raise AssertionError(f"summary.json holds {constant}: not strict JSON")

    return json.loads(text, parse_constant=refuse)


def test_episode_i_sees_the_terrain_of_the_projects_episode_i(peer):
    """The gym env the peer acts in, reset with seed + i, starts where the project's evaluation walkers do (the
    same batched walkers `decentral.evaluation.rollout.run_episodes` steps, with lidar): the same first
    observation, bit for bit, and the same terrain."""
    import gymnasium as gym

    from envs.joint_walker import JointWalkerVecEnv
    from envs.joint_walker.vector import WalkerBatch

    project = JointWalkerVecEnv(num_envs=len(SEEDS), auto_reset=False, lidar_rays=True)
    try:
        project.reset(SEEDS)
        first = project.gym_observation.copy()
    finally:
        project.close()
    walkers = WalkerBatch(len(SEEDS), lidar_rays=True, auto_reset=False)
    walkers.reset(SEEDS)
    for j, seed in enumerate(SEEDS):
        peer_obs = peer.peer_first_observation(seed)
        assert peer_obs.dtype == first.dtype and np.array_equal(peer_obs, first[j]), seed
        env = gym.make(peer.ENV_ID)
        env.reset(seed=seed)
        assert env.unwrapped.terrain_x == walkers.envs[j].terrain_x, seed
        assert env.unwrapped.terrain_y == walkers.envs[j].terrain_y, seed
        env.close()
    assert not np.array_equal(first[0], first[1])  # the seeds do give different terrains
    walkers.close()


def test_a_tiny_run_trains_resumes_and_gets_the_standard_figures(peer, tmp_path):
    from decentral.errors import UserError
    from envs.joint_walker.vector import WalkerBatch

    run = tmp_path / "seed_0"
    tiny = ["--seed", "0", "--out", str(run), "--n-envs", "2", "--n-steps", "64", "--checkpoint-every", "128",
            "--quiet"]
    assert peer.main(["train", "--budget", "128", *tiny]) == 0
    assert sorted(peer.checkpoints(run)) == [128]
    with pytest.raises(UserError, match="already holds a run: pass --resume"):
        peer.main(["train", "--budget", "256", *tiny])
    assert peer.main(["train", "--budget", "256", "--resume", *tiny]) == 0  # one more iteration
    assert sorted(peer.checkpoints(run)) == [128, 256]
    metrics = (run / "metrics.csv").read_text().splitlines()
    assert metrics[0].split(",")[:8] == list(peer.METRICS_COLUMNS[:8]) and len(metrics) == 3
    assert [int(line.split(",")[1]) for line in metrics[1:]] == [128, 256]
    settings = _strict((run / "run.json").read_text())
    assert settings["vec_normalize"] == {"norm_obs": True, "norm_reward": True, "gamma": 0.999}
    assert settings["zoo_settings"] is False and settings["ppo"]["clip_range"] == 0.18

    assert peer.main(["evaluate", str(run), "--episodes", "2"]) == 0
    summary = _strict((run / "eval" / "summary.json").read_text())
    assert summary["episodes"] == 2 and summary["seed"] == 7_000_000 and summary["env_steps"] == 256
    assert summary["solved"] is False and summary["imitation"] is None and summary["standard_evaluation"] is False
    assert math.isclose(summary["mean_return"], np.mean(summary["returns"]), abs_tol=0.01)
    for key in ("return_ci95", "fall_rate", "fall_rate_ci95", "share_300", "gait", "mean_distance"):
        assert key in summary, key

    # The same episodes, replayed action for action in the project's walkers (what its evaluation steps): the
    # same returns, lengths and falls, so the peer's episodes end and score as the project's do.
    model, stats = peer.load_peer(*peer.resolve_checkpoint(run, "latest")[:2])
    episodes = peer.run_peer_episodes(model, stats, SEEDS[:2])
    assert [round(e.native_return, 2) for e in episodes] == summary["returns"]
    walkers = WalkerBatch(2, lidar_rays=True, auto_reset=False)
    walkers.reset(SEEDS[:2])
    running, returns = np.ones(2, dtype=bool), np.zeros(2)
    length, fell = np.zeros(2, dtype=int), np.zeros(2, dtype=bool)
    for t in range(max(e.length for e in episodes)):
        action = np.stack([e.actions[min(t, e.length - 1)] for e in episodes])
        _, _, native, terminated, truncated, *_, hull_x, fell_now, _ = walkers.step(action, active=running)
        returns += native
        length += running
        fell[running] = fell_now[running]
        running &= ~(terminated | truncated)
    walkers.close()
    assert not running.any()
    assert length.tolist() == [e.length for e in episodes]
    assert fell.tolist() == [e.fell for e in episodes]
    assert np.allclose(returns, [e.native_return for e in episodes], atol=1e-6)


def test_bad_arguments_are_one_line_errors(peer, tmp_path):
    from decentral.errors import UserError

    for argv, message in [(["train", "--out", str(tmp_path / "r"), "--n-envs", "0"], "--n-envs must be"),
                          (["train", "--budget", "x", "--out", str(tmp_path / "r")], "invalid int value"),
                          (["evaluate", str(tmp_path)], "not a run folder"),
                          (["evaluate", str(tmp_path), "--episodes", "0"], "--episodes must be")]:
        with pytest.raises(UserError, match=message) as error:
            peer.main(argv)
        assert "\n" not in str(error.value)
    assert not (tmp_path / "r").exists()
