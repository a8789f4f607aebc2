"""`decentral evaluate` on tiny runs, and `decentral reference record`."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli as cli


@pytest.fixture(scope="module")
def own_run(tiny_run, tmp_path_factory) -> Path:
    """A copy of the session's tiny run: these tests write its eval/ folder."""
    return Path(shutil.copytree(tiny_run, tmp_path_factory.mktemp("evaluate") / "run"))


def test_evaluate_writes_json_figures_and_video(own_run):
    result = cli("evaluate", str(own_run), "--episodes", "2", "--json", "--video")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["episodes"] == 2 and len(summary["returns"]) == 2
    for key in ("mean_return", "std_return", "mean_distance", "falls", "mean_length"):
        assert np.isfinite(summary[key])
    assert 1 <= summary["mean_length"] <= 60  # the tiny run's env.max_cycles
    assert len(summary["gait_per_episode"]) == 2 and isinstance(summary["gait"]["alternating"], bool)
    assert summary["mean_return"] == pytest.approx(np.mean(summary["returns"]), abs=0.01)
    names = {"joint_angles.png", "phase_portraits.png", "actions.png", "gait_diagram.png", "hip_phase.png",
             "training.png", "episode.gif", "summary.json"}
    assert names <= {p.name for p in (own_run / "eval").iterdir()}
    for name in names - {"summary.json"}:
        assert (own_run / "eval" / name).stat().st_size > 1000
    # Deterministic policy, fixed seeds: evaluating twice gives the same returns.
    again = json.loads(cli("evaluate", str(own_run), "--episodes", "2", "--json").stdout)
    assert again["returns"] == summary["returns"]


def test_evaluate_bad_run_folder_is_one_line(tmp_path):
    result = cli("evaluate", str(tmp_path / "missing"))
    assert result.returncode == 2 and "run folder" in result.stderr and "not found" in result.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    result = cli("evaluate", str(empty))
    assert result.returncode == 2 and "has no checkpoint" in result.stderr
    (empty / "checkpoints").mkdir()
    (empty / "checkpoints" / "model_3.pt").write_bytes(b"not a checkpoint")
    result = cli("evaluate", str(empty))
    assert result.returncode == 2 and "could not be read" in result.stderr
    assert result.stderr.strip().count("\n") == 0


def test_reference_record_writes_a_loadable_gait(own_run, tmp_path):
    from envs.joint_walker import load_reference_gait

    out = tmp_path / "gait.npz"
    result = cli("reference", "record", str(own_run), "--out", str(out), "--steps", "300", "--skip", "50")
    # An untrained policy usually falls; that is a clean one-line error, otherwise a valid gait file.
    if result.returncode == 0:
        gait = load_reference_gait(out)
        assert gait.cycle_length >= 8 and np.all(np.abs(gait.actions) <= 1)
    else:
        assert result.returncode == 2 and "reference record:" in result.stderr and not out.exists()


# The ablate tests are in tests/e2e/test_ablation_*.py.
