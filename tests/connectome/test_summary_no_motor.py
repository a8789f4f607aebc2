"""`connectome summary` on a graph without motor neurons: statistics first, then one line why, exit 2."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from decentral.cli import main
from decentral.connectome import write_synthetic_connectome


@pytest.fixture(scope="module")
def interneurons_only(tmp_path_factory):
    """The synthetic connectome with every motor neuron (and its edges) removed, like the report's
    1,101-interneuron whole-neuropil graphs."""
    folder = write_synthetic_connectome(tmp_path_factory.mktemp("no_motor"), seed=0, legs=2)
    neurons = pd.read_csv(folder / "neurons.csv")
    motor = set(neurons.loc[neurons["class"].str.contains("motor"), "bodyId"])
    pd.DataFrame(neurons[~neurons["bodyId"].isin(motor)]).to_csv(folder / "neurons.csv", index=False)
    for name in ("connections.csv", "roi-connections.csv"):
        table = pd.read_csv(folder / name)
        table[~table["bodyId_pre"].isin(motor) & ~table["bodyId_post"].isin(motor)].to_csv(folder / name, index=False)
    return folder


def test_text_summary_prints_statistics_then_one_line_why(interneurons_only, capsys):
    assert main(["connectome", "summary", "--source", str(interneurons_only)]) == 2
    captured = capsys.readouterr()
    for label in ("neurons:       186 (0 motor", "edges:", "synapses", "transmitters:", "leg neuropils: LegNpT1_L"):
        assert label in captured.out
    assert "walker wiring" not in captured.out
    error = captured.err.strip().splitlines()
    assert len(error) == 1
    assert "no joint can be selected" in error[0] and "no motor neurons" in error[0]


def test_json_summary_has_the_statistics_and_the_reason(interneurons_only, capsys):
    assert main(["connectome", "summary", "--json", "--source", str(interneurons_only)]) == 2
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["connectome"]["neurons"] == 186 and report["connectome"]["motor_neurons"] == 0
    assert report["connectome"]["edges"] > 0 and report["connectome"]["transmitters"]
    assert report["wiring"] is None and "no motor neurons" in report["wiring_error"]
    assert len(captured.err.strip().splitlines()) == 1
