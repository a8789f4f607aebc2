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


def _one_line_error(capsys, *parts: str) -> None:
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    for part in parts:
        assert part in err, err


def test_out_may_not_be_the_input_or_a_folder_and_nothing_is_written(tmp_path, capsys):
    module = benchmark_script("study_table")
    runs = _runs(tmp_path)
    before = runs.read_bytes()
    assert module.main([str(runs), "--out", str(runs)]) == 2
    _one_line_error(capsys, "--out", "is also an input of this command")
    assert runs.read_bytes() == before  # the input is not replaced by the table
    (tmp_path / "folder").mkdir()
    assert module.main([str(runs), "--out", str(tmp_path / "folder")]) == 2
    _one_line_error(capsys, "is a folder")
    (tmp_path / "notes.md").write_text("my notes\n")
    assert module.main([str(runs), "--out", str(tmp_path / "notes.md")]) == 2
    _one_line_error(capsys, "notes.md exists and is a file this command did not write")
    assert (tmp_path / "notes.md").read_text() == "my notes\n"
    # Its own earlier table is replaced.
    assert module.main([str(runs), "--out", str(tmp_path / "t.md")]) == 0
    assert module.main([str(runs), "--out", str(tmp_path / "t.md")]) == 0


@pytest.mark.parametrize("cell, says", [("", "column fresh_best.mean_return: empty"),
                                        ("abc", "column fresh_best.mean_return: 'abc' is not a finite number"),
                                        ("nan", "column fresh_best.mean_return: empty"),
                                        ("inf", "is not a finite number")])
def test_a_figure_cell_that_is_not_a_number_is_refused_not_dropped(tmp_path, capsys, cell, says):
    text = _runs(tmp_path).read_text().splitlines()
    fields = text[3].split(",")  # line 4: setting full, seed 2
    fields[2] = cell
    text[3] = ",".join(fields)
    (tmp_path / "bad.csv").write_text("\n".join(text) + "\n")
    assert benchmark_script("study_table").main([str(tmp_path / "bad.csv"), "--out", str(tmp_path / "t.md")]) == 2
    _one_line_error(capsys, "bad.csv line 4 (setting 'full', seed 2)", says)
    assert not (tmp_path / "t.md").exists()


def test_an_empty_cell_of_the_training_mean_names_its_column(tmp_path, capsys):
    runs = pd.read_csv(_runs(tmp_path))
    runs.loc[7, "return_at_1500000"] = float("nan")  # a run that ended before the last --at
    runs.to_csv(tmp_path / "short.csv", index=False)
    assert benchmark_script("study_table").main([str(tmp_path / "short.csv"), "--out", str(tmp_path / "t.md")]) == 2
    _one_line_error(capsys, "line 9 (setting 'none', seed 2), column return_at_1500000 (the training mean at the end")


def test_header_only_empty_file_and_text_seed_are_one_line_errors(tmp_path, capsys):
    module = benchmark_script("study_table")
    (tmp_path / "header.csv").write_text("setting,seed,fresh_best.mean_return\n")
    assert module.main([str(tmp_path / "header.csv"), "--out", str(tmp_path / "t.md")]) == 2
    _one_line_error(capsys, "header.csv has a header but no runs")
    (tmp_path / "empty.csv").write_text("")
    assert module.main([str(tmp_path / "empty.csv"), "--out", str(tmp_path / "t.md")]) == 2
    _one_line_error(capsys, "empty.csv is empty")
    (tmp_path / "seed.csv").write_text("setting,seed,fresh_best.mean_return\nfull,zero,1.0\n")
    assert module.main([str(tmp_path / "seed.csv"), "--out", str(tmp_path / "t.md")]) == 2
    _one_line_error(capsys, "seed.csv line 2, column seed: 'zero' is not an integer seed")
    assert not (tmp_path / "t.md").exists()


def test_one_run_per_setting_says_n_a_for_the_interval_and_the_p_values(tmp_path):
    pd.DataFrame({"setting": ["full", "none"], "seed": [0, 0],
                  "fresh_best.mean_return": [250.0, 240.0]}).to_csv(tmp_path / "one.csv", index=False)
    out = tmp_path / "t.md"
    assert benchmark_script("study_table").main([str(tmp_path / "one.csv"), "--out", str(out)]) == 0
    none = next(line for line in out.read_text().splitlines() if "`none`" in line).split(" | ")
    assert none[3] == "240.0 (n/a: one run)" and none[4] == "-10.0 (n/a: one run)"
    assert none[5] == "n/a" and none[6].rstrip(" |") == "n/a"


def test_a_large_table_draws_its_permutations_seeded_in_bounded_memory(tmp_path):
    import resource

    import numpy as np

    n = 10_000
    values = np.random.default_rng(1).normal(size=n)
    values[n // 2:] += 0.05
    pd.DataFrame({"setting": ["a"] * (n // 2) + ["b"] * (n // 2), "seed": list(range(n // 2)) * 2,
                  "fresh_best.mean_return": values}).to_csv(tmp_path / "big.csv", index=False)
    module = benchmark_script("study_table")
    out = tmp_path / "t.md"
    assert module.main([str(tmp_path / "big.csv"), "--out", str(out)]) == 0
    first = out.read_text()
    assert "20,000 drawn by a generator seeded 0" in first
    assert module.main([str(tmp_path / "big.csv"), "--out", str(out)]) == 0
    assert out.read_text() == first  # seeded: the same p again
    # ~5 GB before the resamples were batched; the whole test process stays far below that.
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 2_000_000  # KB


def test_figures_reads_only_the_named_columns_so_an_unused_empty_one_is_no_error(tmp_path, capsys):
    runs = pd.read_csv(_runs(tmp_path))
    runs["fresh_best.fall_rate"] = [0.1] * 10
    runs["return_at_2000000"] = [20.0] * 8 + [None, None]  # two runs ended before 2M steps
    runs.to_csv(tmp_path / "short.csv", index=False)
    module = benchmark_script("study_table")
    out = tmp_path / "table.md"
    # Every figure (the default): the training mean at the end is the empty return_at_2000000, refused.
    assert module.main([str(tmp_path / "short.csv"), "--out", str(out)]) == 2
    assert "line 10 (setting 'none', seed 3), column return_at_2000000" in capsys.readouterr().err
    assert module.main([str(tmp_path / "short.csv"), "--out", str(out),
                        "--figures", "fresh_best.mean_return,fresh_best.fall_rate"]) == 0
    text = out.read_text()
    assert "| best.pt, standard evaluation |" in text and "| falls per episode, best.pt |" in text
    assert "training mean" not in text and "generator seeded 0" in text.splitlines()[0]
    # A named figure is still checked, and a name outside the table's figures is refused.
    runs.loc[3, "fresh_best.fall_rate"] = float("inf")
    runs.to_csv(tmp_path / "short.csv", index=False)
    assert module.main([str(tmp_path / "short.csv"), "--out", str(out), "--figures", "fresh_best.fall_rate"]) == 2
    err = capsys.readouterr().err
    assert "line 5 (setting 'full', seed 3), column fresh_best.fall_rate" in err and "not a finite number" in err
    assert module.main([str(tmp_path / "short.csv"), "--out", str(out), "--figures", "return_at_500000"]) == 2
    err = capsys.readouterr().err
    assert "'return_at_500000' is not a figure of this table" in err and len(err.strip().splitlines()) == 1
