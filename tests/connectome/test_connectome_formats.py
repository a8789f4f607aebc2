"""The same graph, exported in each accepted layout and file format, loads to the same `Connectome`.

The exports are built here from the synthetic tables (never from the shared MANC files), renamed
and retyped the way each real exporter writes them.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from decentral.connectome import generate_synthetic_tables, load_connectome, select_walker_wiring
from decentral.connectome.tables import canonical_columns, strip_neo4j_suffix, EDGE_ALIASES


@pytest.fixture(scope="module")
def tables():
    return generate_synthetic_tables(seed=3, legs=2)


@pytest.fixture(scope="module")
def reference(tables, tmp_path_factory):
    directory = tmp_path_factory.mktemp("csv")
    tables.neurons.to_csv(directory / "neurons.csv", index=False)
    tables.connections.to_csv(directory / "connections.csv", index=False)
    tables.roi_connections.to_csv(directory / "roi-connections.csv", index=False)
    return load_connectome(directory)


def same_graph(a, b) -> None:
    key = ["bodyId_pre", "bodyId_post"]
    pd.testing.assert_frame_equal(a.edges.sort_values(key).reset_index(drop=True),
                                  b.edges.sort_values(key).reset_index(drop=True), check_dtype=False)
    columns = ["type", "is_motor", "transmitter", "leg_neuropils", "home_neuropil", "is_interleg"]
    pd.testing.assert_frame_equal(a.neurons[columns].sort_index(), b.neurons[columns].sort_index())
    assert a.dropped["edges_below_min_weight"] == b.dropped["edges_below_min_weight"]
    wa, wb = select_walker_wiring(a), select_walker_wiring(b)
    assert wa.summary()["joints"] == wb.summary()["joints"]
    assert wa.summary()["interface_edges"] == wb.summary()["interface_edges"]


def test_neuprint_python_traced_adjacency_names(tables, reference, tmp_path):
    tables.neurons.to_csv(tmp_path / "traced-neurons.csv", index=False)
    tables.connections.to_csv(tmp_path / "traced-total-connections.csv", index=False)
    tables.roi_connections.to_csv(tmp_path / "traced-roi-connections.csv", index=False)
    loaded = load_connectome(tmp_path)
    assert loaded.layout == "neuPrint traced-adjacency tables"
    same_graph(loaded, reference)


@pytest.mark.parametrize("suffix", [".feather", ".parquet"])
def test_binary_formats(tables, reference, tmp_path, suffix):
    write = {".feather": pd.DataFrame.to_feather, ".parquet": pd.DataFrame.to_parquet}[suffix]
    write(tables.neurons, tmp_path / f"neurons{suffix}")
    write(tables.connections, tmp_path / f"connections{suffix}")
    write(tables.roi_connections, tmp_path / f"roi-connections{suffix}")
    same_graph(load_connectome(tmp_path), reference)


def test_manc_flat_export_with_properties_feather(tables, reference, tmp_path):
    adjacency = tmp_path / "manc-traced-adjacencies-v1.0"
    adjacency.mkdir()
    tables.neurons[["bodyId", "type", "instance"]].to_csv(adjacency / "traced-neurons.csv", index=False)
    tables.connections.to_csv(adjacency / "traced-connections.csv", index=False)
    tables.roi_connections.to_csv(adjacency / "traced-connections-per-roi.csv", index=False)
    # The property table covers more bodies than were traced; list cells for the ROI columns.
    untraced = pd.DataFrame({"bodyId": [1, 2], "type": ["IN99A001", "IN99A002"], "class": ["intrinsic neuron"] * 2})
    properties = pd.concat([tables.neurons.drop(columns=["instance"]), untraced], ignore_index=True)
    properties.to_feather(tmp_path / "manc-v1.0-neuron-properties.feather")
    loaded = load_connectome(adjacency)
    assert loaded.layout.startswith("MANC flat export")
    assert loaded.n_neurons == len(tables.neurons)  # the traced list decides which neurons exist
    assert loaded.files["properties"].endswith("manc-v1.0-neuron-properties.feather")
    same_graph(loaded, reference)


def neo4j_tables(tables):
    neurons = tables.neurons.rename(columns={c: f"{c}:string" for c in tables.neurons.columns if c != "bodyId"})
    neurons.insert(0, ":ID(Body-ID)", tables.neurons["bodyId"])
    neurons = neurons.rename(columns={"bodyId": "bodyId:long"})
    neurons[":LABEL"] = "Neuron;manc_Neuron;Segment"
    neurons["LegNp(T1)(L):boolean"] = True
    info = {}
    for row in tables.roi_connections.itertuples(index=False):
        info.setdefault((row.bodyId_pre, row.bodyId_post), {})[row.roi] = {"pre": max(1, row.weight // 4), "post": int(row.weight)}
    edges = pd.DataFrame({
        ":START_ID(Body-ID)": tables.connections["bodyId_pre"],
        "weightHR:int": tables.connections["weight"] + 3,  # must not be picked over weight:int
        "weight:int": tables.connections["weight"],
        "weightHP:int": np.maximum(tables.connections["weight"] - 1, 0),
        ":END_ID(Body-ID)": tables.connections["bodyId_post"],
        "roiInfo:string": [json.dumps(info[(a, b)]) for a, b in zip(tables.connections["bodyId_pre"], tables.connections["bodyId_post"])],
    })
    return neurons, edges


def test_manc_neo4j_feather_export(tables, reference, tmp_path):
    neurons, edges = neo4j_tables(tables)
    neurons.to_feather(tmp_path / "Neuprint_Neurons_manc_v1.ftr")
    edges.to_feather(tmp_path / "Neuprint_Neuron_Connections_manc_v1.ftr")
    loaded = load_connectome(tmp_path)
    assert loaded.layout == "MANC Neo4j feather export"
    assert loaded.roi_edges is not None and loaded.roi_edges["weight"].sum() == reference.roi_edges["weight"].sum()
    same_graph(loaded, reference)


def test_single_file_path_and_explicit_files(tables, reference, tmp_path):
    tables.neurons.to_csv(tmp_path / "neurons.csv", index=False)
    tables.connections.to_csv(tmp_path / "connections.csv", index=False)
    tables.roi_connections.to_csv(tmp_path / "roi-connections.csv", index=False)
    same_graph(load_connectome(tmp_path / "neurons.csv"), reference)
    other = tmp_path / "elsewhere"
    other.mkdir()
    tables.connections.rename(columns={"bodyId_pre": "source", "bodyId_post": "target", "weight": "syn_count"}).to_csv(
        other / "my_edges.csv", index=False)
    explicit = load_connectome(tmp_path, edges=other / "my_edges.csv")
    assert explicit.files["edges"].endswith("my_edges.csv")
    same_graph(explicit, reference)


def test_min_weight_drops_and_counts(tables, tmp_path):
    tables.neurons.to_csv(tmp_path / "neurons.csv", index=False)
    tables.connections.to_csv(tmp_path / "connections.csv", index=False)
    weights = tables.connections["weight"]
    for threshold in (1, 5, 20):
        loaded = load_connectome(tmp_path, min_weight=threshold)
        assert loaded.n_edges == int((weights >= threshold).sum())
        assert loaded.dropped["edges_below_min_weight"] == int((weights < threshold).sum())
        assert loaded.dropped["synapses_below_min_weight"] == float(weights[weights < threshold].sum())
        assert loaded.edges["weight"].min() >= threshold


def test_suffix_stripping_and_alias_priority():
    assert strip_neo4j_suffix(":ID(Body-ID)") == "bodyId"
    assert strip_neo4j_suffix(":START_ID(Body-ID)") == "bodyId_pre"
    assert strip_neo4j_suffix(":END_ID(Body-ID)") == "bodyId_post"
    assert strip_neo4j_suffix("type:string") == "type"
    assert strip_neo4j_suffix("position:point{srid:9157}") == "position"
    assert strip_neo4j_suffix("inputRois:string[]") == "inputRois"
    assert strip_neo4j_suffix("LegNp(T1)(L):boolean") == "LegNp(T1)(L)"
    frame = pd.DataFrame(columns=[":START_ID(Body-ID)", "weightHR:int", "weight:int", ":END_ID(Body-ID)"])
    renamed = canonical_columns(frame, EDGE_ALIASES)
    assert list(renamed.columns) == ["bodyId_pre", "weightHR", "weight", "bodyId_post"]
    only_hr = canonical_columns(pd.DataFrame(columns=["pre", "post", "weightHR:int"]), EDGE_ALIASES)
    assert list(only_hr.columns) == ["bodyId_pre", "bodyId_post", "weight"]
