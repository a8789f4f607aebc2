"""The synthetic default: deterministic, round-trips through the loader, matches STATS.md."""

from __future__ import annotations


import numpy as np
import pandas as pd
import pytest

from decentral.connectome import (
    default_leg_map,
    generate_synthetic_tables,
    load_connectome,
    select_walker_wiring,
    synthetic_connectome,
    write_synthetic_connectome,
)
from decentral.connectome.stats import ks_distance, view_statistics
from decentral.connectome.synthetic import BODY_ID_BASE, CALIBRATION, WEIGHT_MU, WEIGHT_SIGMA
from decentral.errors import UserError

FILES = ("neurons.csv", "connections.csv", "roi-connections.csv", "SYNTHETIC.md")


def test_same_seed_same_files_other_seed_other_files(tmp_path):
    a = write_synthetic_connectome(tmp_path / "a", seed=0)
    b = write_synthetic_connectome(tmp_path / "b", seed=0)
    c = write_synthetic_connectome(tmp_path / "c", seed=1)
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert (a / "connections.csv").read_bytes() != (c / "connections.csv").read_bytes()
    assert (a / "neurons.csv").read_bytes() != (c / "neurons.csv").read_bytes()


def test_round_trip_reproduces_the_generated_graph(tmp_path):
    tables = generate_synthetic_tables(seed=5, legs=2)
    write_synthetic_connectome(tmp_path, seed=5, legs=2)
    key = ["bodyId_pre", "bodyId_post"]
    raw = load_connectome(tmp_path, min_weight=1)  # keeps every contact in the files
    pd.testing.assert_frame_equal(raw.edges.sort_values(key).reset_index(drop=True), tables.connections, check_dtype=False)
    pd.testing.assert_frame_equal(raw.roi_edges.sort_values(key + ["roi"]).reset_index(drop=True), tables.roi_connections,
                                  check_dtype=False)
    assert raw.neurons["bodyId"].tolist() == tables.neurons["bodyId"].tolist()
    assert raw.neurons["type"].tolist() == tables.neurons["type"].tolist()
    assert raw.dropped["edges_below_min_weight"] == 0

    default = load_connectome(tmp_path)  # min_weight 5: the sub-threshold contacts go, and are counted
    strong = tables.connections[tables.connections["weight"] >= 5].reset_index(drop=True)
    pd.testing.assert_frame_equal(default.edges.sort_values(key).reset_index(drop=True), strong, check_dtype=False)
    assert default.dropped["edges_below_min_weight"] == len(tables.connections) - len(strong) > 0

    again = synthetic_connectome(seed=5, legs=2)  # the in-memory path goes through the same files
    pd.testing.assert_frame_equal(again.edges, default.edges)


def test_labelled_synthetic_everywhere(tmp_path):
    out = write_synthetic_connectome(tmp_path)
    assert "SYNTHETIC" in (out / "SYNTHETIC.md").read_text()
    loaded = load_connectome(out)
    assert loaded.synthetic and loaded.summary()["synthetic"]
    assert loaded.label.startswith("SYNTHETIC")
    assert loaded.neurons["instance"].str.endswith("(synthetic)").all()
    assert loaded.neurons["dataset"].str.startswith("synthetic MANC-like").all()
    assert (loaded.neurons["bodyId"] >= BODY_ID_BASE).all()
    wiring = select_walker_wiring(loaded)
    assert wiring.synthetic and wiring.summary()["synthetic"]


def test_structure_per_leg():
    connectome = synthetic_connectome(seed=0, legs=2)
    assert connectome.leg_neuropils() == ["LegNpT1_L", "LegNpT1_R"]
    neurons = connectome.neurons
    for leg in ("LegNpT1_L", "LegNpT1_R"):
        home = neurons[neurons["home_neuropil"] == leg]
        assert home["is_motor"].sum() == 50 and len(home) == 143
        assert home["is_interleg"].sum() == 15
    # Inter-leg neurons have >= 5 output synapses in each of >= 2 leg neuropils (from the ROI table).
    rows = connectome.roi_edges[connectome.roi_edges["roi"].str.startswith("LegNp")]
    per_roi = rows.groupby(["bodyId_pre", "roi"])["weight"].sum()
    for body in neurons.loc[neurons["is_interleg"], "bodyId"]:
        assert (per_roi.loc[body] >= 5).sum() >= 2
    assert set(neurons["transmitter"]) == {"acetylcholine", "gaba", "glutamate", "unknown"}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_statistics_within_stated_tolerances_of_stats_md(seed):
    connectome = synthetic_connectome(seed=seed, legs=2)
    for leg in connectome.leg_neuropils():
        stats = view_statistics(connectome, leg)
        off = {key: (round(stats[key], 3), value, tol) for key, (value, tol) in CALIBRATION.items()
               if not abs(stats[key] - value) <= tol}
        assert not off, f"seed {seed} {leg}: statistic (synthetic, MANC, tolerance): {off}"


def test_weights_follow_the_truncated_lognormal_and_the_ks_check_can_fail():
    connectome = synthetic_connectome(seed=0, legs=2)
    weights = connectome.edges["weight"].to_numpy()
    assert weights.min() >= 5
    assert ks_distance(weights) < 0.04
    # The same check rejects the naive fit STATS.md warns about (mu 2.825, sigma 1.024, then cut at 5).
    rng = np.random.default_rng(0)
    naive = np.round(np.exp(rng.normal(2.825, 1.024, 20000)))
    assert ks_distance(naive[naive >= 5]) > 0.1
    assert ks_distance(weights, WEIGHT_MU + 1.0, WEIGHT_SIGMA) > 0.1


def test_default_sizes_fit_two_cpu_training():
    connectome = synthetic_connectome(seed=0, legs=2)  # its build time is benchmarks/connectome_scale.py's
    summary = select_walker_wiring(connectome, {0: "LegNpT1_L", 1: "LegNpT1_R"}).summary()
    for name, joint in summary["joints"].items():
        assert 25 <= joint["neurons"] <= 80, (name, joint["neurons"])
    assert 20 <= summary["coordination"]["neurons"] <= 60
    assert connectome.n_neurons < 400


def test_six_legs():
    connectome = synthetic_connectome(seed=0, legs=6)  # its build time is benchmarks/connectome_scale.py's
    assert connectome.leg_neuropils() == [f"LegNpT{s}_{side}" for s in (1, 2, 3) for side in "LR"]
    neurons = connectome.neurons
    interleg = neurons[neurons["is_interleg"]]
    segments = interleg["leg_neuropils"].map(lambda legs: {leg[6] for leg in legs})
    sides = interleg["leg_neuropils"].map(lambda legs: {leg[-1] for leg in legs})
    assert (segments.map(len) >= 2).any(), "intersegmental neurons"
    assert (sides.map(len) == 2).any(), "contralateral neurons"
    assert (interleg["leg_neuropils"].map(len) == 3).any(), "some reach three leg neuropils"
    wiring = select_walker_wiring(connectome, default_leg_map(connectome))
    assert len(wiring.joints) == 12


def test_bad_arguments():
    with pytest.raises(UserError, match="2 or 6 legs"):
        generate_synthetic_tables(legs=4)
    with pytest.raises(UserError, match="seed"):
        generate_synthetic_tables(seed=-1)
