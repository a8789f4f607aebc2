"""`decentral evaluate` on tiny runs, and `decentral reference record`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
TINY_CONFIG = """\
env: {num_envs: 4, max_cycles: 120}
ppo: {num_steps_per_env: 16, num_mini_batches: 2, num_learning_epochs: 1}
schedule:
  phases: [{start_iteration: 0, learn: [hip]}, {start_iteration: 1, learn: [all]}]
run: {iterations: 2, save_interval: 1, progress: false}
"""


def cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "decentral.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("tiny")
    config = folder / "tiny.yaml"
    config.write_text(TINY_CONFIG)
    result = cli("train", "--config", str(config), "--run-dir", str(folder / "run"))
    assert result.returncode == 0, result.stderr
    return folder / "run"


def test_evaluate_writes_json_figures_and_video(tiny_run):
    result = cli("evaluate", str(tiny_run), "--episodes", "2", "--json", "--video")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["episodes"] == 2 and len(summary["returns"]) == 2
    for key in ("mean_return", "std_return", "mean_distance", "falls", "mean_length"):
        assert np.isfinite(summary[key])
    assert 1 <= summary["mean_length"] <= 120
    assert len(summary["gait_per_episode"]) == 2 and isinstance(summary["gait"]["alternating"], bool)
    assert summary["mean_return"] == pytest.approx(np.mean(summary["returns"]), abs=0.01)
    names = {"joint_angles.png", "phase_portraits.png", "actions.png", "gait_diagram.png", "hip_phase.png",
             "training.png", "episode.gif", "summary.json"}
    assert names <= {p.name for p in (tiny_run / "eval").iterdir()}
    for name in names - {"summary.json"}:
        assert (tiny_run / "eval" / name).stat().st_size > 1000
    # Deterministic policy, fixed seeds: evaluating twice gives the same returns.
    again = json.loads(cli("evaluate", str(tiny_run), "--episodes", "2", "--json").stdout)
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


def test_reference_record_writes_a_loadable_gait(tiny_run, tmp_path):
    from envs.joint_walker import load_reference_gait

    out = tmp_path / "gait.npz"
    result = cli("reference", "record", str(tiny_run), "--out", str(out), "--steps", "300", "--skip", "50")
    # An untrained policy usually falls; that is a clean one-line error, otherwise a valid gait file.
    if result.returncode == 0:
        gait = load_reference_gait(out)
        assert gait.cycle_length >= 8 and np.all(np.abs(gait.actions) <= 1)
    else:
        assert result.returncode == 2 and "reference record:" in result.stderr and not out.exists()


# The ablate tests are in tests/test_ablation_*.py.
