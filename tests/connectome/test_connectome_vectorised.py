"""The vectorised loader, annotation and selection (issue 25) give exactly what the per-row code gave.

The reference is the previous code, kept verbatim in tests/reference_selection.py; each test compares the
whole result (every field, every edge, in order), on the synthetic default, its six-leg variant, the shared
real excerpt when present, and a small MANC-like scaled graph.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import reference_selection as reference
from decentral.connectome import load_connectome, select_walker_wiring, synthetic_connectome
from decentral.connectome.annotate import _roi_table_counts
from decentral.connectome.loader import _pair_keys
from decentral.connectome.selection import _hop_search, _local_interneurons, _pool_members, _selection_edges
from decentral.connectome.synthetic_scaled import write_scaled_connectome
from decentral.connectome.tables import check_unique, row_keys
from decentral.errors import UserError

EXCERPT = Path(__file__).resolve().parents[3] / "shared" / "connectome" / "manc_t1l_standard_leg"


@pytest.fixture(scope="module")
def default():
    return synthetic_connectome(seed=0, legs=2)


@pytest.fixture(scope="module")
def six_legs():
    return synthetic_connectome(seed=3, legs=6)


@pytest.fixture(scope="module")
def scaled(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scaled")
    write_scaled_connectome(folder, scale=0.05, seed=0)
    return load_connectome(folder)


def assert_same_wiring(new, old):
    assert list(new.joints) == list(old.joints)
    for name in [*new.joints, "coordination"]:
        a, b = new.networks()[name], old.networks()[name]
        assert a.name == b.name and a.mirror_of == b.mirror_of
        np.testing.assert_array_equal(a.body_ids, b.body_ids)
        np.testing.assert_array_equal(a.adjacency, b.adjacency)
        np.testing.assert_array_equal(a.is_motor, b.is_motor)
        np.testing.assert_array_equal(a.hops, b.hops)
        assert (a.types, a.transmitters, a.mn_pool) == (b.types, b.transmitters, b.mn_pool)
    assert new.interface_edges == old.interface_edges
    assert new.hip_knee_edges == old.hip_knee_edges
    assert new.dropped == old.dropped
    assert (new.leg_neuropils, new.mirrored, new.k_hops, new.min_weight, new.hip_knee) == \
        (old.leg_neuropils, old.mirrored, old.k_hops, old.min_weight, old.hip_knee)


@pytest.mark.parametrize("k_hops", [0, 1, 2, 3])
@pytest.mark.parametrize("hip_knee", ["drop", "delayed"])
def test_walker_wiring_equals_the_per_edge_code_on_the_default(default, k_hops, hip_knee):
    kwargs = dict(k_hops=k_hops, min_weight=5, hip_knee=hip_knee)
    new = select_walker_wiring(default, {0: "LegNpT1_L", 1: "LegNpT1_R"}, **kwargs)
    assert new.interface_edges, "a comparison of empty edge lists would prove nothing"
    assert_same_wiring(new, reference.select_walker_wiring(default, {0: "LegNpT1_L", 1: "LegNpT1_R"}, **kwargs))


def test_walker_wiring_equals_the_per_edge_code_on_six_legs_mirrored_and_thresholded(default, six_legs):
    for connectome, legs, kwargs in [
        (six_legs, {0: "LegNpT2_L", 1: "LegNpT3_R"}, dict(k_hops=2, min_weight=5)),
        (six_legs, {0: "LegNpT1_L", 1: "LegNpT2_R", 2: "LegNpT3_L"}, dict(k_hops=3, min_weight=12)),
        (default, {0: "LegNpT1_R", 1: "LegNpT1_R"}, dict(k_hops=2, min_weight=5, mirror=True, hip_knee="delayed")),
    ]:
        assert_same_wiring(select_walker_wiring(connectome, legs, **kwargs),
                           reference.select_walker_wiring(connectome, legs, **kwargs))


def test_walker_wiring_equals_the_per_edge_code_on_a_manc_like_scaled_graph(scaled):
    for kwargs in (dict(k_hops=2, min_weight=5), dict(k_hops=3, min_weight=10, hip_knee="delayed")):
        new = select_walker_wiring(scaled, {0: "LegNpT1_L", 1: "LegNpT1_R"}, **kwargs)
        assert len(new.interface_edges) > 100 and len(new.hip_knee_edges) > 100
        assert_same_wiring(new, reference.select_walker_wiring(scaled, {0: "LegNpT1_L", 1: "LegNpT1_R"}, **kwargs))


@pytest.mark.skipif(not EXCERPT.is_dir(), reason="shared MANC excerpt not present")
def test_walker_wiring_equals_the_per_edge_code_on_the_real_excerpt():
    real = load_connectome(EXCERPT)
    kwargs = dict(k_hops=2, min_weight=5, mirror=True)
    assert_same_wiring(select_walker_wiring(real, {0: "LegNpT1_L", 1: "LegNpT1_L"}, **kwargs),
                       reference.select_walker_wiring(real, {0: "LegNpT1_L", 1: "LegNpT1_L"}, **kwargs))


def test_hop_search_alone_equals_the_per_edge_code_with_exclusions(scaled):
    edges = _selection_edges(scaled, 5)
    pools = {joint: _pool_members(scaled, "LegNpT2_L", joint) for joint in ("hip", "knee")}
    eligible = _local_interneurons(scaled, "LegNpT2_L")
    for k_hops in (1, 2, 4):
        assert _hop_search(edges, pools, eligible, k_hops) == reference.hop_search(edges, pools, eligible, k_hops)
    some = set(sorted(eligible)[::3])
    one = {"knee": pools["knee"]}
    assert _hop_search(edges, one, eligible - some, 3) == reference.hop_search(edges, one, eligible - some, 3)


def test_roi_counts_parse_each_roi_name_once_and_equal_the_per_row_code(default, scaled):
    mixed = pd.DataFrame({
        "bodyId_pre": [1, 1, 1, 2, 2, 3, 3, 3],
        "bodyId_post": [2, 3, 4, 1, 3, 1, 2, 4],
        # two spellings of one leg neuropil, a tract ROI, and a missing ROI name
        "roi": ["LegNp(T1)(L)", "LegNpT1_L", "IntTct", "LegNp(T2)(R)", None, "LegNp(T1)(L)", "LegNpT3_L", "LTct"],
        "weight": [3.5, 2.0, 9.0, 7.0, 4.0, 1.25, 6.0, 8.0],
    })
    for table in (default.roi_edges, scaled.roi_edges, mixed):
        for key in ("bodyId_pre", "bodyId_post"):
            assert _roi_table_counts(table, key) == reference.roi_table_counts(table, key)
    assert _roi_table_counts(mixed, "bodyId_pre")[1] == {"LegNpT1_L": 5.5}


def test_row_keys_find_the_same_duplicates_as_pandas():
    rng = np.random.default_rng(0)
    frame = pd.DataFrame({"a": rng.integers(0, 30, 4000), "b": rng.integers(-5, 5, 4000) * 10**15,
                          "roi": rng.choice(["x", "y", "LegNpT1_L"], 4000)})
    for columns in (["a"], ["a", "b"], ["a", "b", "roi"]):
        keys = row_keys(frame, columns)
        np.testing.assert_array_equal(pd.Series(keys).duplicated().to_numpy(), frame.duplicated(columns).to_numpy())
        assert len(np.unique(keys)) == len(frame.drop_duplicates(columns))


def test_duplicate_edge_message_names_the_first_and_second_rows():
    frame = pd.DataFrame({"bodyId_pre": [1, 2, 3, 2, 2], "bodyId_post": [5, 6, 7, 6, 6], "roi": ["a", "b", "c", "x", "b"]})
    with pytest.raises(UserError, match=r"line 3 and line 6 both give ROI row for edge 2 -> 6 -> b \(1 duplicate"):
        check_unique(frame, ["bodyId_pre", "bodyId_post", "roi"], Path("roi.csv"), "ROI row for edge")
    with pytest.raises(UserError, match=r"line 3 and line 5 both give edge 2 -> 6 \(2 duplicate"):
        check_unique(frame, ["bodyId_pre", "bodyId_post"], Path("e.csv"), "edge")


def test_pair_keys_match_like_a_two_level_index(scaled):
    neurons = pd.Index(scaled.neurons["bodyId"].to_numpy())
    rows, edges = scaled.roi_edges, scaled.edges.iloc[::2]
    fast = pd.Series(_pair_keys(rows, neurons)).isin(_pair_keys(edges, neurons)).to_numpy()
    slow = pd.MultiIndex.from_frame(rows[["bodyId_pre", "bodyId_post"]]).isin(
        pd.MultiIndex.from_frame(edges[["bodyId_pre", "bodyId_post"]]))
    np.testing.assert_array_equal(fast, slow)
    assert 0 < fast.sum() < len(fast)
