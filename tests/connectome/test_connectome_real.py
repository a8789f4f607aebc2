"""The real MANC v1.0 T1-left excerpt in ../shared (read in place, never copied into the project)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from decentral.connectome import load_connectome, select_joint_subgraph, select_walker_wiring
from decentral.connectome.stats import view_statistics
from decentral.errors import UserError

EXCERPT = Path(__file__).parents[2].parent / "shared" / "connectome" / "manc_t1l_standard_leg"

pytestmark = pytest.mark.skipif(
    not (EXCERPT / "neurons.csv").is_file(), reason=f"real MANC excerpt not present at {EXCERPT} (../shared is optional)"
)


@pytest.fixture(scope="module")
def real():
    return load_connectome(EXCERPT)


def test_loads_with_the_documented_counts(real):
    assert real.n_neurons == 143 and real.n_edges == 1624
    assert int(real.neurons["is_motor"].sum()) == 50
    assert real.n_synapses == 52288
    assert real.dropped["edges_below_min_weight"] == 0  # the excerpt was already cut at 5
    assert real.leg_neuropils() == ["LegNpT1_L"]
    assert not real.synthetic


def test_transmitters_follow_the_hemilineage_rule(real):
    interneurons = real.neurons[~real.neurons["is_motor"]]
    assert Counter(interneurons["transmitter"]) == {"gaba": 36, "acetylcholine": 34, "glutamate": 21, "unknown": 2}
    assert set(interneurons.loc[interneurons["transmitter"] == "unknown", "type"]) == {"INXXX464", "INXXX466"}


def test_statistics_code_reproduces_stats_md(real):
    stats = view_statistics(real, "LegNpT1_L")
    assert stats["density"] == pytest.approx(0.0800, abs=5e-5)
    assert stats["reciprocity"] == pytest.approx(0.287, abs=5e-4)
    assert stats["in_in_reciprocity"] == pytest.approx(0.421, abs=5e-4)
    assert stats["zero_out_degree"] == 43 and stats["zero_in_degree"] == 6
    assert stats["mn_with_outputs"] == 9 and stats["mn_output_edges"] == 15
    assert stats["weight_median"] == 13 and stats["weight_q90"] == pytest.approx(75.7)
    assert stats["spearman_in_out"] == pytest.approx(0.37, abs=5e-3)
    assert stats["ks_vs_truncated_lognormal"] == pytest.approx(0.026, abs=0.004)


@pytest.mark.parametrize("joint,pools", [
    ("hip", {"Sternal anterior rotator MN": 2, "Sternal posterior rotator MN": 4, "Pleural remotor/abductor MN": 2}),
    ("knee", {"Ti extensor MN": 2, "Ti flexor MN": 5, "Acc. ti flexor MN": 10}),
])
def test_joint_selection_finds_the_motor_pools_by_type(real, joint, pools):
    sub = select_joint_subgraph(real, "LegNpT1_L", joint, k_hops=2, min_weight=5)
    assert Counter(t for t, m in zip(sub.types, sub.is_motor) if m) == pools
    assert 20 <= int((~sub.is_motor).sum()) <= 60
    # every selected interneuron reaches its own pool inside the subgraph in `hops` steps
    edges = sub.adjacency > 0
    for i in np.flatnonzero(~sub.is_motor):
        assert edges[i, sub.hops == sub.hops[i] - 1].any()
    neurons = real.neurons.loc[sub.body_ids]
    assert not neurons.loc[~neurons["is_motor"], "is_interleg"].any()


def test_joints_are_disjoint_and_coordination_is_inter_leg(real):
    hip = select_joint_subgraph(real, "LegNpT1_L", "hip")
    knee = select_joint_subgraph(real, "LegNpT1_L", "knee")
    assert not set(hip.body_ids.tolist()) & set(knee.body_ids.tolist())
    shared = set(select_joint_subgraph(real, "LegNpT1_L", "hip", exclude=()).body_ids.tolist()) & set(
        select_joint_subgraph(real, "LegNpT1_L", "knee", exclude=()).body_ids.tolist())
    assert len(shared) > 20  # the shared-neuron rule has real work to do here
    wiring = select_walker_wiring(real, {0: "LegNpT1_L"})
    assert real.neurons.loc[wiring.coordination.body_ids, "is_interleg"].all()
    assert wiring.interface_edges and wiring.dropped["joint_to_joint_edges"] > 0


def test_two_walker_legs_need_two_neuropils(real):
    with pytest.raises(UserError, match="no hip motor neurons .* in LegNpT1_R; leg neuropils with motor neurons: LegNpT1_L"):
        select_walker_wiring(real, {0: "LegNpT1_L", 1: "LegNpT1_R"})
    with pytest.raises(UserError, match="both mapped to LegNpT1_L"):
        select_walker_wiring(real, {0: "LegNpT1_L", 1: "LegNpT1_L"})
