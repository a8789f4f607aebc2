"""`brain.bilateral`: one hip and one knee network shared by both legs, and an exactly leg-swap symmetric controller.

What a user trusts here: the two legs really share their parameters (one module, one set of tied interface
weights), swapping the legs' observations and states swaps the actions (also after training steps, also through
the observation normalisers), evaluation unties the copies so that a lesion reaches one leg only, and a config
that cannot be bilateral is a one-line error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import TINY, one_line_error, training_fixture
from conftest import run_cli as cli
from tensordict import TensorDict

from decentral.config import load_config
from decentral.controller.registry import CONTROLLERS
from decentral.errors import UserError
from decentral.assembly.policy import load_trained_policy
from decentral.assembly.parts import assemble, walker_options
from envs.joint_walker import AGENTS

REPO = Path(__file__).resolve().parents[2]
BILATERAL = REPO / "configs" / "bilateral.yaml"
SWAP = [AGENTS.index(f"{a[:-1]}{1 - int(a[-1])}") for a in AGENTS]  # hip_0 <-> hip_1, knee_0 <-> knee_1


def bilateral_config(*overrides: str):
    return load_config(BILATERAL, list(overrides))


def build(config):
    env_spec = walker_options(config).spec()
    obs_dims = {agent: env_spec.obs_dim(agent) for agent in AGENTS}
    spec = CONTROLLERS[config.brain.controller].build(config, obs_dims)
    return spec, assemble(config, spec).build_actor(), obs_dims, env_spec.state_dim


@pytest.fixture(scope="module")
def bilateral():
    torch.manual_seed(0)
    spec, actor, obs_dims, state_dim = build(bilateral_config())
    # Normalisers with non-trivial statistics, so that the swap goes through a real normalisation.
    for _ in range(3):
        actor.update_normalization(TensorDict({a: 1.0 + 2.0 * torch.randn(64, d) for a, d in obs_dims.items()},
                                              batch_size=[64]))
    return spec, actor, obs_dims, state_dim


def observations(obs_dims, state_dim, *batch, seed=0):
    gen = torch.Generator().manual_seed(seed)
    obs = {a: torch.randn(*batch, d, generator=gen) for a, d in obs_dims.items()}
    obs["state"] = torch.zeros(*batch, state_dim)
    return obs


def swapped_obs(obs):
    return {**obs, **{AGENTS[i]: obs[AGENTS[SWAP[i]]] for i in range(len(AGENTS))}}


def swapped_state(actor, h):
    """The union state with the two legs' slots exchanged (the coordination slot stays)."""
    off = actor.union.node_offsets
    parts = [h[..., off[k]:off[k + 1]] for k in range(len(off) - 1)]
    return torch.cat([parts[SWAP[k]] if k < len(AGENTS) else parts[k] for k in range(len(parts))], -1)


def test_legs_share_one_hip_and_one_knee_network(bilateral):
    spec, actor, _, _ = bilateral
    assert spec.shared_nets == [0, 1, 0, 1, 4]
    nets = actor.union.nets
    assert nets[0] is nets[2] and nets[1] is nets[3] and nets[0] is not nets[1]
    assert actor.normalizers[0] is actor.normalizers[2] and actor.normalizers[1] is actor.normalizers[3]
    # Every delayed edge touching a leg is tied to (or is) its leg-swapped image, with the same synapse count.
    edges = np.asarray(spec.delayed_edges)
    swap_net = np.array(SWAP + [4])
    for i, tie in enumerate(spec.delayed_ties):
        a, src, b, dst, count = edges[i]
        image = edges[tie]
        assert tie <= i and image[4] == count and image[1] == src and image[3] == dst
        assert (image[0], image[2]) in {(a, b), (swap_net[int(a)], swap_net[int(b)])}
    assert sum(t != i for i, t in enumerate(spec.delayed_ties)) == len(edges) // 2
    # One copy of each parameter: the default controller's count minus leg 1's networks.
    _, default_actor, _, _ = build(load_config(REPO / "configs" / "default.yaml"))
    n_params = sum(p.numel() for p in actor.union.parameters())
    per_net = [sum(p.numel() for p in net.parameters()) for net in actor.union.nets]
    assert n_params == per_net[0] + per_net[1] + per_net[4] + actor.union.delayed_weight.numel()
    assert n_params < sum(p.numel() for p in default_actor.union.parameters())


def test_swapping_the_legs_swaps_the_actions(bilateral):
    _, actor, obs_dims, state_dim = bilateral
    obs = observations(obs_dims, state_dim, 5)
    h = torch.randn(5, actor.hidden_size)
    with torch.no_grad():
        mean, h_new = actor.tick(TensorDict(obs, batch_size=[5]), h)
        mean_s, h_new_s = actor.tick(TensorDict(swapped_obs(obs), batch_size=[5]), swapped_state(actor, h))
    torch.testing.assert_close(mean_s[:, SWAP], mean, rtol=0, atol=1e-6)
    torch.testing.assert_close(swapped_state(actor, h_new_s), h_new, rtol=0, atol=1e-6)
    assert (mean[:, 0] - mean[:, 2]).abs().max() > 1e-3  # the legs' inputs differ, so their actions do


def test_symmetry_survives_training_steps(bilateral):
    """A loss on leg 1's actions alone trains the shared networks; the controller stays exactly symmetric."""
    _, actor, obs_dims, state_dim = bilateral
    actor = __import__("copy").deepcopy(actor)
    T, B = 12, 4
    obs = observations(obs_dims, state_dim, T, B, seed=1)
    masks = torch.ones(T, B, dtype=torch.bool)
    h0 = torch.randn(1, B, actor.hidden_size)
    optimiser = torch.optim.Adam(actor.parameters(), lr=1e-2)
    hip = actor.union.nets[0]
    before = hip.edge_weight.detach().clone()
    for _ in range(3):
        optimiser.zero_grad()
        mean = actor(TensorDict(obs, batch_size=[T, B]), masks=masks, hidden_state=h0)
        (mean[..., 2] ** 2 + mean[..., 3]).sum().backward()  # leg 1 only
        assert hip.edge_weight.grad.abs().sum() > 0
        optimiser.step()
    assert not torch.equal(hip.edge_weight, before)
    weights = actor.union.delayed_weights().detach()
    torch.testing.assert_close(weights, weights[actor.union.delayed_tie], rtol=0, atol=0)
    with torch.no_grad():
        mean = actor(TensorDict(obs, batch_size=[T, B]), masks=masks, hidden_state=h0)
        mean_s = actor(TensorDict(swapped_obs(obs), batch_size=[T, B]), masks=masks,
                       hidden_state=swapped_state(actor, h0))
    torch.testing.assert_close(mean_s[..., SWAP], mean, rtol=0, atol=1e-5)


def test_untie_keeps_the_function_and_separates_the_copies(bilateral):
    _, actor, obs_dims, state_dim = bilateral
    actor = __import__("copy").deepcopy(actor)
    obs = TensorDict(observations(obs_dims, state_dim, 3, seed=2), batch_size=[3])
    h = torch.randn(3, actor.hidden_size)
    with torch.no_grad():
        tied, _ = actor.tick(obs, h)
        actor.untie()
        untied, _ = actor.tick(obs, h)
    torch.testing.assert_close(untied, tied, rtol=0, atol=1e-6)
    assert actor.union.nets[0] is not actor.union.nets[2] and not actor.union.tied
    assert actor.normalizers[0] is not actor.normalizers[2]
    with torch.no_grad():
        actor.union.nets[0].readout_weight.zero_()  # reaches hip_0 only now
        lesioned, _ = actor.tick(obs, h)
    assert torch.allclose(lesioned[:, 2], tied[:, 2], atol=1e-6)
    assert not torch.allclose(lesioned[:, 0], tied[:, 0], atol=1e-3)


@pytest.mark.parametrize("overrides, expected", [
    ((["connectome.mirror=false", "connectome.leg_neuropils={0: LegNpT1_L, 1: LegNpT1_R}"]),
     "shares one network between hip_0 and hip_1, but their connectome subgraphs differ"),
    ((["brain.coordination=rewired"]), "needs leg-swap symmetric wiring"),
])
def test_wiring_that_is_not_leg_symmetric_is_one_line(overrides, expected):
    with pytest.raises(UserError, match=expected) as error:
        build(bilateral_config(*overrides))
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("override, expected", [
    ("brain.controller=mlp_per_joint", "needs `brain.controller: decentral`"),
    ("schedule.phases=[{start_iteration: 0, learn: [hip_0, knee_0, knee_1]}]", "names hip_0 without hip_1"),
    ("schedule.phases=[{start_iteration: 0, learn: [all], weights: {knee_0: {native: 0.5}}}]",
     "weights.knee_0` in .* differs from knee_1's"),
])
def test_config_that_cannot_share_is_one_line(override, expected):
    with pytest.raises(UserError, match=expected):
        bilateral_config(override)


@training_fixture(scope="module")
def trained(tmp_path_factory):
    run = tmp_path_factory.mktemp("bilateral") / "run"
    result = cli("train", "--config", str(BILATERAL), "--run-dir", str(run), *TINY, "--set", "run.iterations=2")
    assert result.returncode == 0, result.stderr
    return run


def test_a_bilateral_run_trains_saves_and_evaluates_untied(trained):
    payload = torch.load(sorted((trained / "checkpoints").glob("model_*.pt"))[-1], weights_only=False)
    state = payload["algorithm"]["actor_state_dict"]
    for name in ("edge_weight", "input_weight", "readout_weight"):
        torch.testing.assert_close(state[f"union.nets.2.{name}"], state[f"union.nets.0.{name}"], rtol=0, atol=0)
    assert payload["controller_spec"]["shared_nets"] == [0, 1, 0, 1, 4]
    policy = load_trained_policy(trained)
    assert policy.actor.union.nets[0] is not policy.actor.union.nets[2]  # untied for lesions
    result = cli("robustness", str(trained), "--cases", "native", "--episodes", "1", "--lesions", "hip_0_silenced",
                 "--lesion-cases", "native", "--out", str(trained.parent / "robust"))
    assert result.returncode == 0, result.stderr
    assert (trained.parent / "robust" / "lesions.md").is_file()


def test_bilateral_error_from_the_cli_is_one_line(tmp_path):
    result = cli("train", "--config", str(BILATERAL), "--run-dir", str(tmp_path / "run"), *TINY,
                 "--set", "run.iterations=1", "--set", "connectome.mirror=false",
                 "--set", "connectome.leg_neuropils={0: LegNpT1_L, 1: LegNpT1_R}")
    assert result.returncode != 0
    assert "connectome.mirror: true" in one_line_error(result)
    assert not (tmp_path / "run" / "checkpoints").exists()
