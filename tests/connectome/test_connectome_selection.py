"""Selection rules on a hand-built connectome whose right answer can be worked out on paper.

Left leg (LegNpT1_L), edges pre -> post (synapses):
  a -> H1 10        hip at hop 1
  t -> H1 7, t -> K2 7   tie at hop 1 -> hip (rule: equal synapses -> hip)
  s -> H1 6, s -> K1 9   shared at hop 1 -> knee (more synapses onto the knee pool)
  b -> K1 10        knee at hop 1
  c -> a 8          hip at hop 2
  d -> s 5          knee at hop 2 (through s, which the knee claimed)
  e -> c 12         hop 3: only with k_hops >= 3
  f -> X 20         X is a Tr flexor MN (neither hip nor knee): f is never selected
  g -> a 3          below min_weight 5: dropped at load, counted
  a -> b 6          hip_0 -> knee_0: dropped from the wiring, counted
  I -> a 9, b -> I 7     I is inter-leg (outputs in T1_L and T1_R): coordination
Right leg (LegNpT1_R): ar -> HR 11, br -> KR 8, I -> ar 5.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from decentral.connectome import (
    COORDINATION,
    JOINT_MN_TYPES,
    load_connectome,
    partition_leg,
    select_joint_subgraph,
    select_walker_wiring,
)
from decentral.connectome.selection import joint_pool
from decentral.errors import UserError

IDS = {name: 100 + i for i, name in enumerate(
    ["H1", "H2", "K1", "K2", "X", "a", "t", "s", "b", "c", "d", "e", "f", "g", "I", "HR", "KR", "ar", "br"]
)}
NAMES = {v: k for k, v in IDS.items()}
MN_TYPES = {
    "H1": ("Sternal anterior rotator MN", "L"), "H2": ("Sternal posterior rotator MN", "L"),
    "K1": ("Ti flexor MN", "L"), "K2": ("Acc. ti flexor MN", "L"), "X": ("Tr flexor MN", "L"),
    "HR": ("Pleural remotor/abductor MN", "R"), "KR": ("Ti extensor MN", "R"),
}
EDGES = [
    ("a", "H1", 10), ("t", "H1", 7), ("t", "K2", 7), ("s", "H1", 6), ("s", "K1", 9), ("b", "K1", 10),
    ("c", "a", 8), ("d", "s", 5), ("e", "c", 12), ("f", "X", 20), ("g", "a", 3), ("a", "b", 6),
    ("I", "a", 9), ("b", "I", 7), ("ar", "HR", 11), ("br", "KR", 8), ("I", "ar", 5),
]


def write_tiny(directory: Path) -> Path:
    rows = []
    for name, body in IDS.items():
        if name in MN_TYPES:
            cell_type, side = MN_TYPES[name]
            rows.append({"bodyId": body, "type": cell_type, "class": "motor neuron", "outputRois": "",
                         "somaNeuromere": "T1", "rootSide": f"{side}HS", "predictedNt": ""})
        else:
            rois = {"I": "LegNp(T1)(L);LegNp(T1)(R);IntTct", "ar": "LegNp(T1)(R)", "br": "LegNp(T1)(R)"}
            rows.append({"bodyId": body, "type": f"IN19A{body:03d}", "class": "intrinsic neuron",
                         "outputRois": rois.get(name, "LegNp(T1)(L)"), "somaNeuromere": "T1", "rootSide": "",
                         "predictedNt": "acetylcholine" if name in ("s", "I") else ""})
    directory.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(directory / "neurons.csv", index=False)
    pd.DataFrame([(IDS[a], IDS[b], w) for a, b, w in EDGES],
                 columns=["bodyId_pre", "bodyId_post", "weight"]).to_csv(directory / "connections.csv", index=False)
    return directory


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return load_connectome(write_tiny(tmp_path_factory.mktemp("tiny")))


def names(sub) -> set[str]:
    return {NAMES[int(b)] for b in sub.body_ids}


def test_loader_drops_only_the_weak_edge_and_counts_it(tiny):
    assert tiny.n_edges == len(EDGES) - 1
    assert tiny.dropped["edges_below_min_weight"] == 1
    assert tiny.dropped["synapses_below_min_weight"] == 3
    assert tiny.neurons.loc[IDS["I"], "is_interleg"]
    assert tiny.neurons.loc[IDS["I"], "leg_neuropils"] == ("LegNpT1_L", "LegNpT1_R")
    assert tiny.neurons.loc[IDS["HR"], "home_neuropil"] == "LegNpT1_R"  # from somaNeuromere + rootSide
    assert tiny.neurons.loc[IDS["HR"], "neuropil_source"] == "somaNeuromere+rootSide"
    assert tiny.neurons.loc[IDS["a"], "transmitter"] == "gaba"  # IN19A... -> hemilineage 19A -> GABA
    assert tiny.neurons.loc[IDS["s"], "transmitter"] == "acetylcholine"  # predictedNt wins


def test_shared_neuron_rule_partitions_the_leg(tiny):
    joints = partition_leg(tiny, "LegNpT1_L", k_hops=2, min_weight=5)
    assert names(joints["hip"]) == {"H1", "H2", "a", "t", "c"}
    assert names(joints["knee"]) == {"K1", "K2", "b", "s", "d"}
    hops = {NAMES[int(b)]: int(h) for b, h in zip(joints["hip"].body_ids, joints["hip"].hops)}
    assert hops == {"H1": 0, "H2": 0, "a": 1, "t": 1, "c": 2}


def test_k_hops_and_min_weight_bound_the_search(tiny):
    assert names(select_joint_subgraph(tiny, "LegNpT1_L", "hip", k_hops=1, min_weight=5)) == {"H1", "H2", "a", "t"}
    assert "e" in names(select_joint_subgraph(tiny, "LegNpT1_L", "hip", k_hops=3, min_weight=5))
    assert names(select_joint_subgraph(tiny, "LegNpT1_L", "hip", k_hops=0, min_weight=5)) == {"H1", "H2"}
    # min_weight 8 removes t (7), s -> H1 (6), d -> s (5): c -> a (8) survives.
    assert names(select_joint_subgraph(tiny, "LegNpT1_L", "hip", k_hops=2, min_weight=8)) == {"H1", "H2", "a", "c"}


def test_exclude_searches_one_joint_alone(tiny):
    alone = select_joint_subgraph(tiny, "LegNpT1_L", "hip", k_hops=2, min_weight=5, exclude=())
    assert names(alone) == {"H1", "H2", "a", "t", "s", "c", "d"}
    without_a = select_joint_subgraph(tiny, "LegNpT1_L", "hip", k_hops=2, min_weight=5, exclude=[IDS["a"]])
    assert names(without_a) == {"H1", "H2", "t", "s", "d"}


def test_subgraph_is_plain_numpy_in_documented_order(tiny):
    hip = select_joint_subgraph(tiny, "LegNpT1_L", "hip", k_hops=2, min_weight=5)
    assert [NAMES[int(b)] for b in hip.body_ids] == ["c", "a", "t", "H1", "H2"]  # far hops first, then MN pools
    assert hip.body_ids.dtype == np.int64 and hip.adjacency.dtype == np.float32
    assert hip.adjacency.shape == (5, 5) and hip.is_motor.dtype == bool
    index = {NAMES[int(b)]: i for i, b in enumerate(hip.body_ids)}
    assert hip.adjacency[index["a"], index["H1"]] == 10  # rows presynaptic
    assert hip.adjacency[index["H1"], index["a"]] == 0
    assert hip.adjacency[index["c"], index["a"]] == 8
    assert hip.n_edges == 3 and hip.n_nodes == 5
    assert hip.is_motor.tolist() == [False, False, False, True, True]
    assert hip.pool_roles() == ["", "", "", "swing", "stance"]
    assert set(hip.transmitters) <= {"acetylcholine", "gaba", "glutamate", "unknown"}


def test_walker_wiring_interface_and_dropped_edges(tiny):
    wiring = select_walker_wiring(tiny, {0: "LegNpT1_L", 1: "LegNpT1_R"}, k_hops=2, min_weight=5)
    assert list(wiring.joints) == ["hip_0", "knee_0", "hip_1", "knee_1"]
    assert names(wiring.coordination) == {"I"}
    assert names(wiring.joints["hip_1"]) == {"HR", "ar"}
    edges = {(e.src_net, NAMES[int(wiring.networks()[e.src_net].body_ids[e.src_index])],
              e.dst_net, NAMES[int(wiring.networks()[e.dst_net].body_ids[e.dst_index])], e.weight)
             for e in wiring.interface_edges}
    assert edges == {
        (COORDINATION, "I", "hip_0", "a", 9.0),
        ("knee_0", "b", COORDINATION, "I", 7.0),
        (COORDINATION, "I", "hip_1", "ar", 5.0),
    }
    # a -> b and t -> K2 run hip_0 -> knee_0, s -> H1 runs knee_0 -> hip_0: all three are left out.
    assert wiring.dropped["joint_to_joint_edges"] == 3
    assert wiring.dropped["joint_to_joint_synapses"] == 6 + 7 + 6
    assert wiring.dropped["hip_0->knee_0"] == 2 and wiring.dropped["knee_0->hip_0"] == 1
    # e (hop 3), f (drives another joint's MN) and g (its only edge was below min_weight)
    assert wiring.dropped["local_interneurons_beyond_k_hops"] == 3
    summary = wiring.summary()
    assert summary["interface_edges"] == {"total": 3, "joint_to_coordination": 1, "coordination_to_joint": 2}
    assert summary["joints"]["knee_0"]["motor_pools"] == {"Ti flexor": 1, "Acc. ti flexor": 1}
    all_ids = np.concatenate([s.body_ids for s in wiring.networks().values()])
    assert len(all_ids) == len(set(all_ids.tolist())), "a neuron belongs to one network only"


def test_walker_wiring_errors(tiny):
    with pytest.raises(UserError, match="both mapped to LegNpT1_L"):
        select_walker_wiring(tiny, {0: "LegNpT1_L", 1: "LegNp(T1)(L)"})
    with pytest.raises(UserError, match=r"no hip motor neurons .* in LegNpT2_L; leg neuropils with motor neurons: LegNpT1_L, LegNpT1_R"):
        select_walker_wiring(tiny, {0: "LegNpT1_L", 1: "LegNpT2_L"})
    with pytest.raises(UserError, match="not a leg neuropil"):
        select_walker_wiring(tiny, {0: "T1 left"})
    with pytest.raises(UserError, match="below the loader's"):
        select_walker_wiring(tiny, {0: "LegNpT1_L"}, min_weight=2)
    with pytest.raises(UserError, match="unknown joint"):
        select_joint_subgraph(tiny, "LegNpT1_L", "ankle", 2, 5)
    with pytest.raises(UserError, match="no knee motor neurons"):
        select_joint_subgraph(replace(tiny, neurons=tiny.neurons.drop(index=[IDS["K1"], IDS["K2"]])), "LegNpT1_L", "knee", 2, 5)


def test_joint_pool_prefixes_do_not_overlap():
    assert joint_pool("Ti flexor MN", "knee") == "Ti flexor"
    assert joint_pool("Acc. ti flexor MN", "knee") == "Acc. ti flexor"
    assert joint_pool("acc. ti flexor mn", "knee") == "Acc. ti flexor"
    assert joint_pool("Ti flexors", "knee") is None
    assert joint_pool("Tr flexor MN", "knee") is None
    assert joint_pool("Sternal anterior rotator MN", "hip") == "Sternal anterior rotator"
    assert set(JOINT_MN_TYPES) == {"hip", "knee"}
