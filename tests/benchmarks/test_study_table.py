"""`benchmarks/study_table.py`: a study's settings against its reference, from `benchmarks/learning.py`'s runs."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from benchmark_scripts import benchmark_script


def _runs(tmp_path: Path) -> Path:
    # Five seeds each; `none` is `full` + 5 on every seed, so the groups never overlap.
    full = [250.0, 251.0, 252.0, 253.0, 254.0]
    runs = pd.DataFrame({"setting": ["full"] * 5 + ["none"] * 5, "seed": [0, 1, 2, 3, 4] * 2,
                         "fresh_best.mean_return": full + [v + 5 for v in full],
                         "return_at_500000": [0.0] * 10, "return_at_1500000": [10.0] * 5 + [12.0] * 5})
    runs.to_csv(tmp_path / "learning_runs.csv", index=False)
    return tmp_path / "learning_runs.csv"


def test_the_table_gives_welch_and_the_exact_permutation_p(tmp_path):
    out = tmp_path / "table.md"
    assert benchmark_script("study_table").main([str(_runs(tmp_path)), "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    rows = [line.split(" | ") for line in lines if line.startswith("| best.pt")]
    none = next(row for row in rows if "`none`" in row[1])
    assert none[3].startswith("257.0 [") and none[4].startswith("+5.0 [")
    # Every one of the 252 relabellings of 5 + 5 seeds: only the observed split and its mirror are as extreme.
    assert float(none[6].rstrip(" |")) == pytest.approx(2 / 252, abs=5e-4)
    training = next(line for line in lines if line.startswith("| training mean") and "none" in line)
    assert "12.0" in training and "+2.0" in training  # the last --at column, not the first


def test_an_unknown_reference_and_a_table_without_fresh_evaluations_are_one_line_errors(tmp_path, capsys):
    module = benchmark_script("study_table")
    assert module.main([str(_runs(tmp_path)), "--out", str(tmp_path / "t.md"), "--reference", "ful"]) == 2
    assert "no setting 'ful' in the table (settings: full, none)" in capsys.readouterr().err
    pd.DataFrame({"setting": ["full"], "seed": [0]}).to_csv(tmp_path / "bare.csv", index=False)
    assert module.main([str(tmp_path / "bare.csv"), "--out", str(tmp_path / "t.md")]) == 2
    err = capsys.readouterr().err
    assert "bare.csv has no column fresh_best.mean_return" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "t.md").exists()


def test_group_by_compares_runs_across_settings_by_another_column(tmp_path, capsys):
    runs = pd.read_csv(_runs(tmp_path))
    runs["fresh_best.alternating"] = [1.0, 0.0, 0.0, 0.0, 0.0] * 2  # seed 0 of both settings alternates
    runs.to_csv(tmp_path / "grouped.csv", index=False)
    out = tmp_path / "table.md"
    module = benchmark_script("study_table")
    assert module.main([str(tmp_path / "grouped.csv"), "--out", str(out), "--group-by", "fresh_best.alternating",
                        "--reference", "fresh_best.alternating = False"]) == 0
    rows = [line.split(" | ") for line in out.read_text().splitlines() if line.startswith("| best.pt")]
    alternating = next(row for row in rows if "= True" in row[1])
    # Seed 0's two runs (250, 255) against the other eight (mean 255.0), counted as runs, not seeds.
    assert alternating[2] == "2" and alternating[3].startswith("252.5 [") and alternating[4].startswith("-2.5 [")
    assert module.main([str(tmp_path / "grouped.csv"), "--out", str(tmp_path / "t.md"), "--group-by", "gait"]) == 2
    assert "no column 'gait' to group by" in capsys.readouterr().err
    assert not (tmp_path / "t.md").exists()
