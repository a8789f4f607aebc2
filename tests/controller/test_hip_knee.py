"""Hip-knee edges: `drop` leaves a leg's hip and knee networks unconnected, `delayed` joins them one tick late."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from actor_rollout import rollout
from decentral.brain.init import transmitter_signs
from decentral.cli import main
from decentral.config import load_config
from decentral.connectome import select_walker_wiring, synthetic_connectome
from decentral.controller import build_controller_spec, load_wiring
from decentral.models import DecentralActor
from envs.joint_walker import AGENTS, JointWalkerSpec

T, B, T0 = 8, 3, 3


def make_actor(hip_knee: str, coordination: str = "none", init: str = "pytorch") -> DecentralActor:
    config = load_config(None, [f"connectome.hip_knee_edges={hip_knee}", f"brain.coordination={coordination}",
                                f"brain.init={init}", "brain.hidden_init=zeros"])
    spec = JointWalkerSpec(neighbourhood_k=config.env.neighbourhood_k)
    dims = {a: spec.obs_dim(a) for a in AGENTS}
    controller = build_controller_spec(config.brain, load_wiring(config.connectome), list(AGENTS), dims)
    obs = TensorDict({a: torch.zeros(B, d) for a, d in dims.items()}, batch_size=[B])
    torch.manual_seed(0)
    return DecentralActor(obs, {"actor": list(AGENTS)}, "actor", len(AGENTS), controller=controller,
                          obs_normalization=False).eval()


def perturbed_pair(actor: DecentralActor, agent: str) -> tuple[torch.Tensor, torch.Tensor]:
    """Actions without and with a perturbation of `agent`'s own observation at tick T0 only."""
    g = torch.Generator().manual_seed(1)
    dims = {a: actor.union.nets[k].n_inputs for k, a in enumerate(actor.agents)}
    base = [TensorDict({a: torch.randn(B, d, generator=g) for a, d in dims.items()}, batch_size=[B])
            for _ in range(T)]
    perturbed = [obs.clone() for obs in base]
    perturbed[T0][agent] += 2.0
    return rollout(actor, base), rollout(actor, perturbed)


@pytest.mark.parametrize("leg", [0, 1])
@pytest.mark.parametrize("source, target", [("hip", "knee"), ("knee", "hip")])
def test_delayed_edges_carry_a_perturbation_to_the_other_joint_one_tick_later(leg, source, target):
    actor = make_actor("delayed")
    assert len(actor.union.nets) == len(AGENTS)  # coordination off: only the hip-knee edges join networks
    a, b = perturbed_pair(actor, f"{source}_{leg}")
    src, dst = AGENTS.index(f"{source}_{leg}"), AGENTS.index(f"{target}_{leg}")
    assert (a[T0, :, src] - b[T0, :, src]).abs().max() > 1e-4, "the perturbed joint itself did not respond"
    # One tick of delay: nothing before T0 + 1, a response at T0 + 1.
    assert torch.equal(a[: T0 + 1, :, dst], b[: T0 + 1, :, dst])
    assert (a[T0 + 1, :, dst] - b[T0 + 1, :, dst]).abs().max() > 1e-6, "the delayed edges carried nothing"
    other_leg = [AGENTS.index(f"{j}_{1 - leg}") for j in ("hip", "knee")]
    assert torch.equal(a[..., other_leg], b[..., other_leg]), "a perturbation crossed to the other leg"


@pytest.mark.parametrize("agent", ["hip_0", "knee_1"])
def test_dropped_edges_never_carry_a_perturbation(agent):
    actor = make_actor("drop")
    assert actor.union.delayed_edges == []
    a, b = perturbed_pair(actor, agent)
    others = [k for k, name in enumerate(AGENTS) if name != agent]
    assert torch.equal(a[..., others], b[..., others])


def test_delayed_edges_follow_the_source_init_and_dale_sign_and_train():
    wiring = load_wiring(load_config(None, ["connectome.hip_knee_edges=delayed"]).connectome)
    actor = make_actor("delayed", init="dale")
    union = actor.union
    assert len(union.delayed_edges) == len(wiring.hip_knee_edges) > 0
    for e, ((a, i, b, j, count), edge) in enumerate(zip(union.delayed_edges, wiring.hip_knee_edges)):
        assert (AGENTS[a], i, AGENTS[b], j, count) == (edge.src_net, edge.src_index, edge.dst_net, edge.dst_index,
                                                       edge.weight)
        source = wiring.joints[edge.src_net]
        want = transmitter_signs([source.transmitters[i]], union.nets[a].dale_signs)[0]
        assert float(union.delayed_sign[e]) == want
    effective = union.delayed_weights().detach()
    assert torch.equal(torch.sign(effective), union.delayed_sign)
    # Trainable: a loss on the knee actions puts gradient on the hip -> knee weights.
    actor.train()
    hidden = union.initial_state(B)
    obs = TensorDict({a: torch.randn(B, union.nets[k].n_inputs) for k, a in enumerate(AGENTS)}, batch_size=[B])
    total = 0
    for _ in range(3):
        mean, hidden = actor.tick(obs, hidden)
        total = total + mean[:, AGENTS.index("knee_0")].sum()
    total.backward()
    hip_to_knee = [e for e, (a, _, b, _, _) in enumerate(union.delayed_edges) if (a, b) == (0, 1)]
    assert union.delayed_weight.grad[hip_to_knee].abs().sum() > 0


def test_selection_records_the_edges_and_the_summary_says_which_mode(capsys):
    connectome = synthetic_connectome()
    dropped = select_walker_wiring(connectome, hip_knee="drop")
    kept = select_walker_wiring(connectome, hip_knee="delayed")
    assert dropped.hip_knee_edges == kept.hip_knee_edges
    assert dropped.kept_hip_knee_edges() == [] and kept.kept_hip_knee_edges() == kept.hip_knee_edges
    n, synapses = len(kept.hip_knee_edges), sum(e.weight for e in kept.hip_knee_edges)
    # Every hip-knee edge lies inside one leg; with `drop` they are what is left out (no cross-leg edges here).
    assert all(e.src_net.rsplit("_")[1] == e.dst_net.rsplit("_")[1] != "" for e in kept.hip_knee_edges)
    assert dropped.dropped["joint_to_joint_edges"] == n and dropped.dropped["joint_to_joint_synapses"] == synapses
    assert kept.dropped["joint_to_joint_edges"] == 0
    assert kept.summary()["hip_knee_edges"]["mode"] == "delayed"
    assert kept.summary()["hip_knee_edges"]["edges"] == n
    assert main(["connectome", "summary", "--synthetic", "--hip-knee", "delayed"]) == 0
    assert f"hip-knee edges (delayed): {n:,}" in capsys.readouterr().out
    assert main(["connectome", "summary", "--synthetic"]) == 0
    out = capsys.readouterr().out
    assert f"hip-knee edges (drop): {n:,}" in out and "dropped" in out


def test_default_stays_drop():
    assert load_config(None).connectome.hip_knee_edges == "drop"
    assert load_wiring(load_config(None).connectome).hip_knee == "drop"
