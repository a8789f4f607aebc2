"""`decentral connectome summary | synth | plot` end to end through the CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from decentral.cli import main

EXCERPT = Path(__file__).parents[2].parent / "shared" / "connectome" / "manc_t1l_standard_leg"


def test_summary_synthetic_text(capsys):
    assert main(["connectome", "summary", "--synthetic"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("source:        [SYNTHETIC] synthetic MANC-like connectome (seed 0, 2 legs)")
    for name in ("hip_0", "knee_0", "hip_1", "knee_1", "coordination", "interface edges", "joint-to-joint"):
        assert name in out


def test_summary_json_and_stats(capsys):
    assert main(["connectome", "summary", "--json", "--stats", "--seed", "1", "--k-hops", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["connectome"]["synthetic"] is True
    assert report["connectome"]["neurons"] == 286
    assert report["wiring"]["k_hops"] == 1
    assert set(report["wiring"]["joints"]) == {"hip_0", "knee_0", "hip_1", "knee_1"}
    assert set(report["statistics"]["legs"]) == {"LegNpT1_L", "LegNpT1_R"}


def test_synth_then_summary_of_the_files(tmp_path, capsys):
    assert main(["connectome", "synth", "--out", str(tmp_path / "syn"), "--seed", "2", "--legs", "6"]) == 0
    assert "wrote SYNTHETIC connectome" in capsys.readouterr().out
    assert main(["connectome", "summary", "--json", "--source", str(tmp_path / "syn"),
                 "--leg-neuropils", "0=LegNpT2_L,1=LegNpT2_R"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["connectome"]["synthetic"] is True  # the files say so, whatever the path
    assert report["wiring"]["leg_neuropils"] == {"0": "LegNpT2_L", "1": "LegNpT2_R"}


@pytest.mark.skipif(not (EXCERPT / "neurons.csv").is_file(), reason=f"real MANC excerpt not present at {EXCERPT}")
def test_summary_of_the_real_excerpt(capsys):
    assert main(["connectome", "summary", "--source", str(EXCERPT), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["connectome"]["neurons"] == 143 and report["connectome"]["edges"] == 1624
    assert report["connectome"]["synthetic"] is False
    assert list(report["wiring"]["joints"]) == ["hip_0", "knee_0"]


@pytest.mark.parametrize("view", ["adjacency", "graph"])
def test_plot_writes_an_image(tmp_path, capsys, view):
    out = tmp_path / f"{view}.png"
    assert main(["connectome", "plot", "--synthetic", "--view", view, "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert f"wrote {view} view" in capsys.readouterr().out
