"""`benchmarks/study_points.py`: a study's seeds as points, from `benchmarks/learning.py`'s per-run table."""

from __future__ import annotations

import pandas as pd
from benchmark_scripts import benchmark_script


def test_writes_a_figure_of_every_setting(tmp_path):
    runs = pd.DataFrame({"setting": ["full"] * 3 + ["none"] * 2, "seed": [0, 1, 2, 0, 1],
                         "fresh_best.mean_return": [250.0, 270.0, 205.0, 80.0, -5.0],
                         "fresh_best.hip_phase_R": [0.3, 0.85, 0.2, 0.5, 0.9]})
    runs.to_csv(tmp_path / "learning_runs.csv", index=False)
    out = tmp_path / "points.png"
    assert benchmark_script("study_points").main([str(tmp_path / "learning_runs.csv"), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_table_without_fresh_evaluations_is_a_one_line_error(tmp_path, capsys):
    pd.DataFrame({"setting": ["full"], "seed": [0], "best_return": [1.0]}).to_csv(tmp_path / "t.csv", index=False)
    assert benchmark_script("study_points").main([str(tmp_path / "t.csv"), "--out", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err
    assert "t.csv has no column fresh_best.mean_return" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p.png").exists()


def test_out_is_checked_and_cells_must_be_numbers(tmp_path, capsys):
    module = benchmark_script("study_points")
    runs = pd.DataFrame({"setting": ["full"] * 2, "seed": [0, 1], "fresh_best.mean_return": [250.0, float("nan")],
                         "fresh_best.hip_phase_R": [0.3, 0.5]})
    runs.to_csv(tmp_path / "r.csv", index=False)
    before = (tmp_path / "r.csv").read_bytes()
    assert module.main([str(tmp_path / "r.csv"), "--out", str(tmp_path / "r.csv")]) == 2
    assert "is also an input of this command" in capsys.readouterr().err
    assert (tmp_path / "r.csv").read_bytes() == before
    assert module.main([str(tmp_path / "r.csv"), "--out", str(tmp_path)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert module.main([str(tmp_path / "r.csv"), "--out", str(tmp_path / "p.png")]) == 2
    err = capsys.readouterr().err
    assert "r.csv line 3 (setting 'full', seed 1), column fresh_best.mean_return: empty" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "p.png").exists()
