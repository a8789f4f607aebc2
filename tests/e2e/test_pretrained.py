"""The controller shipped with the package loads, acts and walks as its provenance says.

If a code change breaks loading, or changes what the shipped weights do, this fails: re-train or re-ship with
`python -m decentral.pretrained RUN_DIR` (see PROVENANCE.md).
"""

from __future__ import annotations

import json

import pytest
from conftest import run_cli

from decentral.assembly.policy import load_trained_policy
from decentral.evaluation.rollout import run_episode
from decentral.pretrained import available, pretrained_run_dir


def test_the_default_controller_ships_small():
    assert "default" in available()
    folder = pretrained_run_dir("default")
    checkpoints = list((folder / "checkpoints").glob("model_*.pt"))
    assert len(checkpoints) == 1 and checkpoints[0].stat().st_size < 300_000
    assert (folder / "PROVENANCE.md").is_file() and (folder / "metrics.csv").is_file()


def test_the_shipped_controller_reproduces_its_recorded_first_episode():
    folder = pretrained_run_dir("default")
    recorded = json.loads((folder / "provenance.json").read_text())
    policy = load_trained_policy(folder)
    episode = run_episode(policy, seed=recorded["eval_seed"])
    assert episode.native_return == pytest.approx(recorded["returns"][0], abs=1.0)


def test_evaluate_pretrained_from_the_cli(tmp_path):
    out = run_cli("evaluate", "--pretrained", "default", "--episodes", "1", "--out", str(tmp_path / "eval"))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "eval" / "summary.json").is_file()
    bad = run_cli("evaluate", "--pretrained", "nope")
    assert bad.returncode == 2 and "no pretrained controller 'nope'" in bad.stderr


def test_a_stripped_run_folder_keeps_what_re_makes_its_tables(tiny_run, tmp_path):
    from decentral.pretrained import strip_run_folder

    kept = strip_run_folder(tiny_run, tmp_path / "kept" / "seed_0")
    assert sorted(p.name for p in (kept / "checkpoints").iterdir()) == ["best.json", "best.pt", "model_2.pt"]
    import gzip

    import pandas as pd

    from decentral.pretrained import kept_metrics_column, thin_metrics

    # The curve thinned to the columns its readers use (every row, each cell as logged): the losses per agent, the
    # timings, the std are gone; the tables' and training.png's columns are there.
    full = pd.read_csv(tiny_run / "metrics.csv")
    thinned = pd.read_csv(kept / "metrics.csv.gz")
    assert gzip.decompress((kept / "metrics.csv.gz").read_bytes()).decode() == thin_metrics(
        (tiny_run / "metrics.csv").read_text())
    assert list(thinned.columns) == [c for c in full.columns if kept_metrics_column(c)]
    assert {"steps_per_s", "loss.entropy", "action_std"} <= set(full.columns) - set(thinned.columns)
    assert {"iteration", "env_steps", "mean_return", "phase", "loss.value", "eval_return"} <= set(thinned.columns)
    assert thinned.equals(full[thinned.columns])
    best = load_trained_policy(kept, "best")
    assert best.iteration == json.loads((kept / "checkpoints" / "best.json").read_text())["iteration"]
    assert load_trained_policy(kept, "latest").iteration == 2
    import torch

    stripped = torch.load(kept / "checkpoints" / "model_2.pt", weights_only=False)
    assert set(stripped["algorithm"]) == {"actor_state_dict"}
    trained = torch.load(tiny_run / "checkpoints" / "model_2.pt", weights_only=False)["algorithm"]["actor_state_dict"]
    actor = stripped["algorithm"]["actor_state_dict"]
    assert list(actor) == list(trained) and all(torch.equal(actor[k], trained[k]) for k in trained)
    assert actor._metadata == trained._metadata  # load_state_dict reads it
    # Kept again (a study re-made over its runs): the same bytes, so a re-made study changes no kept checkpoint.
    again = strip_run_folder(tiny_run, tmp_path / "again" / "seed_0")
    for name in ("best.pt", "model_2.pt"):
        assert (again / "checkpoints" / name).read_bytes() == (kept / "checkpoints" / name).read_bytes()
