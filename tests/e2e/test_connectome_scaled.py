"""The MANC-sized synthetic connectome (synthetic_scaled.py): deterministic, loadable, linear, MANC-like."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from decentral.cli import main
from decentral.connectome import load_connectome, select_walker_wiring
from decentral.connectome.stats import view_statistics
from decentral.connectome.synthetic import CALIBRATION
from decentral.connectome.synthetic_scaled import (
    FULL_LEG_INTERNEURONS,
    LEGS,
    OTHER_MODULE_SIZE,
    generate_scaled_tables,
    write_scaled_connectome,
)
from decentral.errors import UserError


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scaled")
    tables = write_scaled_connectome(folder, scale=0.1, seed=0)
    return folder, tables


def test_same_seed_same_tables_other_seed_other_edges():
    a, b, c = (generate_scaled_tables(0.05, seed) for seed in (0, 0, 1))
    for name in ("neurons", "connections", "roi_connections"):
        assert getattr(a, name).equals(getattr(b, name))
    assert not a.connections.equals(c.connections)
    assert len(a.neurons) == len(c.neurons)


def test_neurons_and_connections_grow_linearly_with_the_scale():
    small, large = generate_scaled_tables(0.125), generate_scaled_tables(0.25)
    n_small = LEGS * (50 + round(FULL_LEG_INTERNEURONS * 0.125)) + round(24 * 0.125) * OTHER_MODULE_SIZE
    assert len(small.neurons) == n_small
    neurons = len(large.neurons) / len(small.neurons)
    edges = len(large.connections) / len(small.connections)
    assert 1.8 < neurons < 2.0
    assert 0.9 < edges / neurons < 1.2, (neurons, edges)  # edges grow like neurons (a dense model: squared)
    assert small.connections["weight"].min() >= 1
    strong = (large.connections["weight"] >= 5).mean()
    assert 0.35 < strong < 0.65  # sub-threshold contacts about as many as real edges, as in a raw export


def test_files_load_as_a_labelled_six_leg_connectome(written):
    folder, tables = written
    connectome = load_connectome(folder)
    assert connectome.synthetic and connectome.n_neurons == len(tables.neurons)
    assert connectome.n_edges == int((tables.connections["weight"] >= 5).sum())
    assert connectome.leg_neuropils() == ["LegNpT1_L", "LegNpT1_R", "LegNpT2_L", "LegNpT2_R", "LegNpT3_L", "LegNpT3_R"]
    summary = connectome.summary()
    n_in = round(FULL_LEG_INTERNEURONS * 0.1)
    for leg in summary["legs"].values():
        assert leg["motor_neurons"] == 50
        assert leg["local_interneurons"] + leg["inter_leg_neurons_with_soma_here"] == n_in
        assert 0.1 < leg["inter_leg_neurons_with_soma_here"] / n_in < 0.22
    assert summary["neurons_without_leg_neuropil"] == 2 * OTHER_MODULE_SIZE  # non-leg modules stay out of the legs
    assert (tables.neurons["instance"].str.endswith("(synthetic)")).all()
    assert "synthetic" in (folder / "SYNTHETIC.md").read_text().lower()


def test_a_leg_keeps_the_weight_and_transmitter_statistics_of_the_small_model(written):
    stats = view_statistics(load_connectome(written[0]), "LegNpT2_R")
    for key in ("weight_median", "weight_q90", "weight_mean", "reciprocal_to_one_way_weight_ratio",
                "ks_vs_truncated_lognormal", "gaba_fraction", "acetylcholine_fraction",
                "glutamate_fraction"):
        target, tolerance = CALIBRATION[key]
        assert abs(stats[key] - target) <= tolerance, (key, stats[key], target)
    # Degrees are not the excerpt's: the interneuron out-degree is held at LEG_IN_IN_OUT_DEGREE at every scale.
    assert 0.2 < stats["reciprocity"] < 0.6 and stats["spearman_in_out"] > 0.2


def test_walker_selection_and_large_threshold_on_the_scaled_files(written):
    connectome = load_connectome(written[0], min_weight=10)
    wiring = select_walker_wiring(connectome, {0: "LegNpT1_L", 1: "LegNpT1_R"}, k_hops=3, min_weight=10)
    local = connectome.summary()["legs"]["LegNpT1_L"]["local_interneurons"]
    leg0 = sum(s.n_nodes - int(s.is_motor.sum()) for name, s in wiring.joints.items() if name.endswith("_0"))
    assert leg0 > 0.8 * local  # the large selection: most of the leg's local interneurons
    assert wiring.coordination.n_nodes > 0 and wiring.interface_edges


def test_bad_scale_and_legs_are_one_line_errors(tmp_path, capsys):
    for scale in (0, 1.5, "x"):
        with pytest.raises(UserError, match="scale"):
            generate_scaled_tables(scale)
    with pytest.raises(UserError, match="seed"):
        generate_scaled_tables(0.05, seed=-1)
    assert main(["connectome", "synth", "--scale", "2", "--out", str(tmp_path / "a")]) == 2
    assert main(["connectome", "synth", "--scale", "0.05", "--legs", "2", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "must be in [0.02, 1]" in err and "always has 6 legs" in err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_synth_cli_writes_the_scaled_files(tmp_path, capsys):
    assert main(["connectome", "synth", "--scale", "0.03", "--seed", "2", "--out", str(tmp_path)]) == 0
    assert "6 legs" in capsys.readouterr().out
    again = generate_scaled_tables(0.03, seed=2)
    loaded = load_connectome(tmp_path, min_weight=1)
    assert loaded.n_edges == len(again.connections)
    np.testing.assert_array_equal(loaded.edges["weight"].to_numpy(), again.connections["weight"].to_numpy())


def test_scale_benchmark_prints_each_stage_and_leaves_no_tables_behind(tmp_path):
    repo = Path(__file__).resolve().parents[2]
    result = subprocess.run([sys.executable, str(repo / "benchmarks" / "connectome_scale.py"), "--sizes", "0.03"],
                            capture_output=True, text=True, cwd=repo, env={**os.environ, "TMPDIR": str(tmp_path)},
                            timeout=300)
    assert result.returncode == 0, result.stderr
    row = next(line for line in result.stdout.splitlines() if line.strip().startswith("0.03"))
    neurons = LEGS * (50 + round(FULL_LEG_INTERNEURONS * 0.03)) + OTHER_MODULE_SIZE
    assert f"{neurons:,}" in row and len(row.split()) == 16  # size, counts, gen, 4 stages, chain, s/M, 5 RSS figures
    assert "meets the goal" in result.stdout
    assert list(tmp_path.iterdir()) == []  # the generated tables lived in a temporary folder, now removed
