"""Mirrored walker legs: two walker legs on one fly leg neuropil get identical, non-colliding copies."""

from __future__ import annotations

import json
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from conftest import run_cli as cli
import torch

from decentral.brain import BrainRNN, BrainRNNUnion
from decentral.config import load_config
from decentral.connectome import load_connectome, select_walker_wiring, synthetic_connectome
from decentral.controller import build_controller_spec, load_wiring
from decentral.errors import UserError
from envs.joint_walker import AGENTS, JointWalkerSpec

REPO = Path(__file__).resolve().parents[2]
EXCERPT = REPO.parent / "shared" / "connectome" / "manc_t1l_standard_leg"
needs_excerpt = pytest.mark.skipif(not (EXCERPT / "neurons.csv").is_file(),
                                   reason=f"real MANC excerpt not present at {EXCERPT} (../shared is optional)")
ONE_LEG_TWICE = {0: "LegNpT1_L", 1: "LegNpT1_L"}
TINY = ["--set", "env.num_envs=4", "--set", "env.max_cycles=60", "--set", "ppo.num_steps_per_env=16",
        "--set", "ppo.num_mini_batches=2", "--set", "ppo.num_learning_epochs=1", "--set", "run.progress=false",
        "--set", "run.iterations=1", "--set", "run.export=false", "--set", "run.eval_interval=0"]


@pytest.fixture(scope="module")
def synthetic():
    return synthetic_connectome()


@pytest.fixture(scope="module")
def real():
    if not (EXCERPT / "neurons.csv").is_file():
        pytest.skip(f"real MANC excerpt not present at {EXCERPT} (../shared is optional)")
    return load_connectome(EXCERPT)


def as_graph(adjacency: np.ndarray) -> nx.DiGraph:
    graph = nx.DiGraph()
    graph.add_nodes_from(range(adjacency.shape[0]))
    graph.add_weighted_edges_from((int(i), int(j), float(adjacency[i, j])) for i, j in zip(*np.nonzero(adjacency)))
    return graph


def check_mirrored(wiring) -> None:
    assert wiring.mirrored == {1: 0}
    for joint in ("hip", "knee"):
        a, b = wiring.joints[f"{joint}_0"], wiring.joints[f"{joint}_1"]
        assert (a.mirror_of, b.mirror_of) == ("", f"{joint}_0")
        # Same neurons in the same order, so the identity is an isomorphism that keeps every synapse count.
        np.testing.assert_array_equal(a.body_ids, b.body_ids)
        np.testing.assert_array_equal(a.adjacency, b.adjacency)
        assert (a.types, a.transmitters, a.mn_pool) == (b.types, b.transmitters, b.mn_pool)
        assert nx.is_isomorphic(as_graph(a.adjacency), as_graph(b.adjacency),
                                edge_match=lambda x, y: x["weight"] == y["weight"])
        assert a.adjacency.sum() == b.adjacency.sum() and a.n_edges == b.n_edges > 0
    ids = np.concatenate([net.node_ids for net in wiring.networks().values()])
    assert len(np.unique(ids)) == len(ids), "node ids collide across the copies"
    # The coordination network reaches both copies through the same interface edges.
    def edges_of(leg: int) -> set:
        rename = {f"hip_{leg}": "hip", f"knee_{leg}": "knee"}
        return {(rename.get(e.src_net, e.src_net), e.src_index, rename.get(e.dst_net, e.dst_net), e.dst_index,
                 e.weight) for e in wiring.interface_edges if {e.src_net, e.dst_net} & set(rename)}
    assert edges_of(0) == edges_of(1) and edges_of(0)
    assert len(wiring.interface_edges) == 2 * len(edges_of(0))


def test_mirroring_the_synthetic_left_leg(synthetic):
    wiring = select_walker_wiring(synthetic, ONE_LEG_TWICE, mirror=True)
    check_mirrored(wiring)
    unmirrored = select_walker_wiring(synthetic, {0: "LegNpT1_L"})
    np.testing.assert_array_equal(wiring.coordination.body_ids, unmirrored.coordination.body_ids)
    summary = wiring.summary()
    assert summary["assumes_bilateral_symmetry"] and summary["mirrored_legs"] == {"1": 0}
    assert summary["joints"]["hip_1"]["mirror_of"] == "hip_0"


@needs_excerpt
def test_mirroring_the_real_excerpt(real):
    wiring = select_walker_wiring(real, ONE_LEG_TWICE, mirror=True)
    check_mirrored(wiring)
    # The coordination network is the excerpt's real inter-leg neurons.
    assert real.neurons.loc[wiring.coordination.body_ids, "is_interleg"].all()
    assert wiring.coordination.n_nodes == 12


def test_sharing_a_neuropil_needs_mirror_and_mirror_needs_a_shared_neuropil(synthetic):
    with pytest.raises(UserError, match=r"both mapped to LegNpT1_L: .*connectome\.mirror: true.*bilateral symmetry"):
        select_walker_wiring(synthetic, ONE_LEG_TWICE)
    with pytest.raises(UserError, match="nothing to mirror"):
        select_walker_wiring(synthetic, {0: "LegNpT1_L", 1: "LegNpT1_R"}, mirror=True)
    with pytest.raises(UserError, match="at most two walker legs"):
        select_walker_wiring(synthetic, {0: "LegNpT1_L", 1: "LegNpT1_L", 2: "LegNpT1_L"}, mirror=True)


def test_mirrored_controller_round_trips_through_wiring():
    config = load_config(None, ["connectome.leg_neuropils={0: LegNpT1_L, 1: LegNpT1_L}", "connectome.mirror=true"])
    spec = JointWalkerSpec(neighbourhood_k=config.env.neighbourhood_k)
    dims = {a: spec.obs_dim(a) for a in AGENTS}
    controller = build_controller_spec(config.brain, load_wiring(config.connectome), list(AGENTS), dims)
    nets = [BrainRNN.from_wiring(w) for w in controller["networks"]]
    # Each copy's network has the same edges and synapse counts as its original.
    assert nets[0].wiring()["edges"] == nets[2].wiring()["edges"]
    assert nets[1].wiring()["edges"] == nets[3].wiring()["edges"]
    union = BrainRNNUnion(nets, [tuple(e) for e in controller["delayed_edges"]])
    wiring = json.loads(json.dumps(union.wiring()))  # what a checkpoint stores
    rebuilt = BrainRNNUnion.from_wiring(wiring)
    rebuilt.load_state_dict(union.state_dict())
    assert rebuilt.wiring() == union.wiring()
    gen = torch.Generator().manual_seed(0)
    xs = [torch.randn(3, n, generator=gen) for n in union.n_inputs]
    h = torch.randn(3, union.hidden_size, generator=gen)
    with torch.no_grad():
        (ya, ha), (yb, hb) = union(xs, h), rebuilt(xs, h)
    torch.testing.assert_close(ha, hb)
    for a, b in zip(ya, yb):
        torch.testing.assert_close(a, b)


def train_and_evaluate(run_dir: Path, config: str, *extra: str) -> dict:
    result = cli("train", "--config", config, "--run-dir", str(run_dir), *TINY, *extra)
    assert result.returncode == 0, result.stderr
    checkpoint = torch.load(run_dir / "checkpoints" / "model_1.pt", weights_only=False)
    names = [w["name"] for w in checkpoint["controller_spec"]["networks"]]
    assert names == ["hip_0", "knee_0", "hip_1", "knee_1", "coordination"]
    result = cli("evaluate", str(run_dir), "--episodes", "1", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["episodes"] == 1 and np.isfinite(summary["mean_return"])
    return summary


def test_checkpoint_of_a_mirrored_synthetic_run_evaluates(tmp_path):
    train_and_evaluate(tmp_path / "run", "configs/default.yaml",
                       "--set", "connectome.leg_neuropils={0: LegNpT1_L, 1: LegNpT1_L}", "--set", "connectome.mirror=true")


@needs_excerpt
def test_real_excerpt_config_trains_and_its_checkpoint_evaluates(tmp_path):
    train_and_evaluate(tmp_path / "run", "configs/real_excerpt.yaml")


def test_real_excerpt_config_names_a_missing_source(tmp_path):
    missing = tmp_path / "no_such_export"
    result = cli("train", "--config", "configs/real_excerpt.yaml", "--run-dir", str(tmp_path / "run"), *TINY,
                 "--set", f"connectome.source={missing}")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(missing) in lines[0] and "connectome.source" in lines[0]
