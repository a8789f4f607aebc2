"""`ppo.symmetry`: the walker's leg swap for rsl_rl's Symmetry extension (the MLP baseline's mirrored augmentation)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import TINY
from conftest import run_cli as cli
from tensordict import TensorDict

from decentral.algorithms.symmetry import ACTION_MIRROR, mirror_walker, mirrored_state
from decentral.config import load_config
from decentral.errors import UserError
from envs.joint_walker import AGENTS, JointWalkerSpec

REPO = Path(__file__).resolve().parents[2]


def walker_observations(steps: int = 60) -> np.ndarray:
    """Real BipedalWalker observations under random actions (the legs in different states)."""
    env = gym.make("BipedalWalker-v3")
    obs, _ = env.reset(seed=4)
    rng = np.random.default_rng(0)
    rows = [obs]
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        rows.append(obs)
    env.close()
    return np.asarray(rows, dtype=np.float32)


def test_the_leg_swap_exchanges_each_joint_and_contact_and_keeps_hull_and_lidar():
    state = torch.as_tensor(walker_observations())
    mirrored = mirrored_state(state)
    torch.testing.assert_close(mirrored_state(mirrored), state, rtol=0, atol=0)  # an involution
    for leg_0, leg_1 in ((4, 9), (5, 10), (6, 11), (7, 12), (8, 13)):  # hip angle, hip speed, knee ..., contact
        torch.testing.assert_close(mirrored[:, leg_0], state[:, leg_1], rtol=0, atol=0)
        torch.testing.assert_close(mirrored[:, leg_1], state[:, leg_0], rtol=0, atol=0)
    keep = [0, 1, 2, 3, *range(14, 24)]
    torch.testing.assert_close(mirrored[:, keep], state[:, keep], rtol=0, atol=0)
    assert (mirrored != state).any()
    assert [AGENTS[k] for k in ACTION_MIRROR] == ["hip_1", "knee_1", "hip_0", "knee_0"]


@pytest.mark.parametrize("k", [0, 1, 3])
def test_mirroring_the_state_mirrors_every_agents_observation(k):
    """What the per-agent groups' swap assumes: agent hip_1's view of the swapped walker is hip_0's view of the
    walker (the agent layouts are mirror images)."""
    spec = JointWalkerSpec(neighbourhood_k=k)
    for obs in walker_observations(10):
        split = spec.split_observation(obs)
        split_mirrored = spec.split_observation(mirrored_state(torch.as_tensor(obs)).numpy())
        for agent, k_image in zip(AGENTS, ACTION_MIRROR):
            np.testing.assert_array_equal(split_mirrored[AGENTS[k_image]], split[agent])


def test_the_batch_is_followed_by_its_mirror():
    state = torch.as_tensor(walker_observations(7))
    spec = JointWalkerSpec()
    groups = {a: torch.as_tensor(np.stack([spec.split_observation(o.numpy())[a] for o in state])) for a in AGENTS}
    obs = TensorDict({"state": state, **groups}, batch_size=[len(state)])
    actions = torch.randn(len(state), 4)
    obs_out, actions_out = mirror_walker(obs=obs, actions=actions)
    assert obs_out.batch_size[0] == 2 * len(state)
    torch.testing.assert_close(obs_out["state"][len(state):], mirrored_state(state))
    torch.testing.assert_close(obs_out["hip_0"][len(state):], groups["hip_1"])
    torch.testing.assert_close(actions_out[len(state):], actions[:, [2, 3, 0, 1]])
    assert mirror_walker(obs=None, actions=actions)[0] is None
    with pytest.raises(ValueError, match="no leg-swap image known for observation group 'extra'"):
        mirror_walker(obs=TensorDict({"extra": state}, batch_size=[len(state)]))


@pytest.mark.parametrize("overrides, expected", [
    (["brain.controller=decentral", "schedule.phases=[{start_iteration: 0, learn: [all]}]"],
     "needs the single-agent MLP"),
    (["env.include_phase_in_state=true"], "needs `env.include_phase_in_state: false`"),
    # The MLP baseline does not read the agents' clock at all: refused as an ignored key, before the symmetry.
    (["env.include_phase_in_obs=true"], "`env.include_phase_in_obs` .* does not read it"),
    (["ppo.symmetry=mirror"], "ppo.symmetry"),
    (["ppo.symmetry=mirror_loss", "ppo.mirror_loss_coef=-1"], "ppo.mirror_loss_coef"),
])
def test_symmetry_that_cannot_apply_is_one_line(overrides, expected):
    with pytest.raises(UserError, match=expected) as error:
        load_config(REPO / "configs" / "mlp_symmetry.yaml", overrides)
    assert "\n" not in str(error.value)


@pytest.mark.e2e
@pytest.mark.parametrize("mode", ["augmentation", "mirror_loss"])
def test_the_baseline_trains_with_symmetry(tmp_path, mode):
    run = tmp_path / mode
    result = cli("train", "--config", str(REPO / "configs" / "mlp_symmetry.yaml"), "--run-dir", str(run), *TINY,
                 "--set", "run.iterations=2", "--set", f"ppo.symmetry={mode}")
    assert result.returncode == 0, result.stderr
    header, *rows = (run / "metrics.csv").read_text().splitlines()
    column = header.split(",").index("loss.symmetry")
    losses = [float(row.split(",")[column]) for row in rows]
    assert len(losses) == 2 and all(np.isfinite(losses)) and max(losses) > 0
