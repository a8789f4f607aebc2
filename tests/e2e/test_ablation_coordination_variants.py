"""Coordination variants against the real wiring of the synthetic default: what each keeps and destroys."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from decentral.config import load_config
from decentral.connectome.selection import COORDINATION
from decentral.controller import build_controller_spec, load_wiring
from decentral.controller.coordination_variants import COORDINATION_VARIANTS, apply_coordination_variant
from decentral.errors import UserError
from envs.joint_walker import AGENTS, JointWalkerSpec


@pytest.fixture(scope="module")
def wiring():
    return load_wiring(load_config(None).connectome)


def edges(wiring, internal=(COORDINATION,)) -> list[tuple[tuple[str, int], tuple[str, int], float]]:
    """The wiring's edges as ((net, node), (net, node), synapses): the internal edges of `internal`, plus
    every interface edge."""
    out = []
    for name, sub in wiring.networks().items():
        if sub is not None and name in internal:
            for i, j in zip(*np.nonzero(sub.adjacency)):
                out.append(((name, int(i)), (name, int(j)), float(sub.adjacency[i, j])))
    between = list(wiring.interface_edges) + wiring.kept_hip_knee_edges()
    out += [((e.src_net, e.src_index), (e.dst_net, e.dst_index), e.weight) for e in between]
    return out


def degrees(edge_list) -> tuple[Counter, Counter]:
    return Counter(a for a, _, _ in edge_list), Counter(b for _, b, _ in edge_list)


def blocks(edge_list) -> Counter:
    return Counter((a[0], b[0]) for a, b, _ in edge_list)


def block_weights(edge_list) -> dict:
    out: dict = {}
    for a, b, w in edge_list:
        out.setdefault((a[0], b[0]), []).append(w)
    return {k: sorted(v) for k, v in out.items()}


def check_simple(edge_list, joints_internal: bool) -> None:
    pairs = [(a, b) for a, b, _ in edge_list]
    assert len(pairs) == len(set(pairs)), "duplicate edge"
    assert all(a != b for a, b in pairs), "self-loop"
    for a, b in pairs:  # no edge between two different joint networks; joints internal only if asked
        assert COORDINATION in (a[0], b[0]) or (joints_internal and a[0] == b[0]), (a, b)


def joints_unchanged(real, variant) -> bool:
    return all(np.array_equal(real.joints[n].adjacency, variant.joints[n].adjacency) for n in real.joints)


def overlap(real_edges, variant_edges) -> float:
    real = {(a, b) for a, b, _ in real_edges}
    return sum((a, b) in real for a, b, _ in variant_edges) / len(real_edges)


def test_rewired_keeps_every_degree_on_the_pathway_and_moves_the_edges(wiring):
    real, rewired = edges(wiring), edges(apply_coordination_variant("rewired", wiring, seed=0))
    assert degrees(rewired) == degrees(real)  # out- and in-degree of every coordination and joint neuron
    assert blocks(rewired) == blocks(real)  # follows from the degrees, as docs/guides/ablations.md says
    assert sorted(w for *_, w in rewired) == sorted(w for *_, w in real)
    check_simple(rewired, joints_internal=False)
    assert joints_unchanged(wiring, apply_coordination_variant("rewired", wiring, seed=0))
    assert overlap(real, rewired) < 0.35, "the interface edges were hardly moved"
    # Which joint networks a coordination neuron talks to is not kept.
    per_neuron = lambda el: Counter((a, b[0]) for a, b, _ in el if a[0] == COORDINATION)  # noqa: E731
    assert per_neuron(rewired) != per_neuron(real)


def test_random_keeps_only_block_counts(wiring):
    real, random = edges(wiring), edges(apply_coordination_variant("random", wiring, seed=0))
    assert blocks(random) == blocks(real)
    assert block_weights(random) == block_weights(real)
    check_simple(random, joints_internal=False)
    assert joints_unchanged(wiring, apply_coordination_variant("random", wiring, seed=0))
    assert degrees(random) != degrees(real)
    assert overlap(real, random) < 0.2


def test_internal_variants_change_only_the_coordination_networks_own_edges(wiring):
    real = edges(wiring)
    for name in ("rewired_internal", "random_internal"):
        variant = apply_coordination_variant(name, wiring, seed=0)
        assert variant.interface_edges == wiring.interface_edges and joints_unchanged(wiring, variant)
        internal = edges(variant, internal=(COORDINATION,))
        assert blocks(internal) == blocks(real)
        assert not np.array_equal(variant.coordination.adjacency, wiring.coordination.adjacency)
    rewired = apply_coordination_variant("rewired_internal", wiring, seed=0).coordination.adjacency > 0
    binary = wiring.coordination.adjacency > 0
    assert np.array_equal(rewired.sum(0), binary.sum(0)) and np.array_equal(rewired.sum(1), binary.sum(1))


def test_rewired_all_keeps_every_neurons_total_degree_and_the_motor_neurons(wiring):
    every = tuple(wiring.networks())
    variant = apply_coordination_variant("rewired_all", wiring, seed=0)
    real, rewired = edges(wiring, every), edges(variant, every)
    assert degrees(rewired) == degrees(real)
    assert sorted(w for *_, w in rewired) == sorted(w for *_, w in real)
    check_simple(rewired, joints_internal=True)
    assert overlap(real, rewired) < 0.35
    for name, sub in wiring.joints.items():
        new = variant.joints[name]
        assert not np.array_equal(new.adjacency, sub.adjacency)
        assert np.array_equal(new.is_motor, sub.is_motor) and np.array_equal(new.body_ids, sub.body_ids)
    # The controller built from it still reads out each joint from its motor neurons.
    config = load_config(None, ["brain.coordination=rewired_all"])
    spec = JointWalkerSpec(neighbourhood_k=config.env.neighbourhood_k)
    controller = build_controller_spec(config.brain, wiring, list(AGENTS), {a: spec.obs_dim(a) for a in AGENTS})
    for k, agent in enumerate(AGENTS):
        net = controller["networks"][k]
        assert sorted(net["output_nodes"]) == np.flatnonzero(wiring.joints[agent].is_motor).tolist()
    assert len(controller["delayed_edges"]) == len(variant.interface_edges)


def test_rewired_all_rewires_the_kept_hip_knee_edges_within_each_leg():
    wiring = load_wiring(load_config(None, ["connectome.hip_knee_edges=delayed"]).connectome)
    assert wiring.kept_hip_knee_edges()
    every = tuple(wiring.networks())
    variant = apply_coordination_variant("rewired_all", wiring, seed=0)
    real, rewired = edges(wiring, every), edges(variant, every)
    assert degrees(rewired) == degrees(real)
    assert sorted(w for *_, w in rewired) == sorted(w for *_, w in real)
    legs = {"hip_0": 0, "knee_0": 0, "hip_1": 1, "knee_1": 1}
    for a, b, _ in rewired:  # joint -> other joint only inside one leg
        if COORDINATION not in (a[0], b[0]) and a[0] != b[0]:
            assert legs[a[0]] == legs[b[0]], (a, b)
    hip_knee = {(e.src_net, e.src_index, e.dst_net, e.dst_index) for e in wiring.kept_hip_knee_edges()}
    moved = {(e.src_net, e.src_index, e.dst_net, e.dst_index) for e in variant.kept_hip_knee_edges()}
    assert moved != hip_knee
    # The pathway controls leave the hip-knee edges alone.
    assert apply_coordination_variant("rewired", wiring, seed=0).kept_hip_knee_edges() == wiring.kept_hip_knee_edges()


@pytest.mark.parametrize("name", ["rewired", "random", "rewired_all"])
def test_variants_are_seeded(wiring, name):
    every = tuple(wiring.networks())
    first = edges(apply_coordination_variant(name, wiring, seed=1), every)
    assert first == edges(apply_coordination_variant(name, wiring, seed=1), every)
    assert first != edges(apply_coordination_variant(name, wiring, seed=2), every)


def test_every_registered_variant_builds_and_config_reads_the_registry(wiring):
    spec = JointWalkerSpec(neighbourhood_k=1)
    dims = {a: spec.obs_dim(a) for a in AGENTS}
    for name, variant in COORDINATION_VARIANTS.items():
        assert variant.keeps and variant.destroys
        config = load_config(None, [f"brain.coordination={name}"])
        controller = build_controller_spec(config.brain, wiring, list(AGENTS), dims)
        assert len(controller["networks"]) == len(AGENTS) + (name != "none")
    with pytest.raises(UserError, match="`brain.coordination` .* expects one of connectome, none, rewired"):
        load_config(None, ["brain.coordination=rewird"])
