"""`benchmarks/learning.py`'s command line: one-line errors before anything is trained, read or written."""

from __future__ import annotations

from pathlib import Path

import pytest
from benchmark_scripts import benchmark_script

from decentral.errors import UserError


def _learning():
    return benchmark_script("learning")


def _run(folder: Path, metrics: str = "iteration,env_steps,mean_return\n0,2048,1.0\n") -> Path:
    folder.mkdir(parents=True)
    (folder / "metrics.csv").write_text(metrics)
    return folder


def test_runs_with_one_label_per_glob_and_kept_metrics(tmp_path):
    import gzip

    module = _learning()
    _run(tmp_path / "a" / "seed_0")
    (tmp_path / "a" / "seed_1").mkdir()
    (tmp_path / "a" / "seed_1" / "metrics.csv.gz").write_bytes(gzip.compress(b"iteration,env_steps,mean_return\n"))
    (tmp_path / "a" / "notes.txt").write_text("not a run")
    runs = module.finished_runs([f"a={tmp_path}/a/*"])
    assert runs == {"a": [tmp_path / "a" / "seed_0", tmp_path / "a" / "seed_1"]}  # a kept run's .gz counts


@pytest.mark.parametrize("argv, says", [
    (["--runs", "a=X", "--runs", "a=Y"], "--runs label 'a' is given twice"),
    (["--runs", "a={tmp}/nothing_*"], "--runs a={tmp}/nothing_*: the pattern matches nothing"),
    (["--runs", "a={tmp}"], "the pattern matches 1 path(s), none a run folder with metrics.csv"),
    (["--runs", "just_a_glob"], "expected LABEL=GLOB"),
    (["--runs", "a={tmp}/run", "--fresh-episodes", "-1"], "--fresh-episodes must be >= 0, got -1"),
    (["--runs", "a={tmp}/run", "--fresh-seed", "-5"], "--fresh-seed must be >= 0, got -5"),
    (["--runs", "a={tmp}/run", "--out", "{tmp}/file.txt"], "--out {tmp}/file.txt is not a folder"),
    (["--runs", "a={tmp}/header_only"], "header_only/metrics.csv has a header but no rows"),
])
def test_bad_arguments_are_one_line_errors_before_anything_is_written(tmp_path, argv, says):
    _run(tmp_path / "run")
    _run(tmp_path / "header_only", "iteration,env_steps,mean_return\n")
    (tmp_path / "file.txt").write_text("mine\n")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "out")]
    if "X" in argv[1]:
        argv = [a.replace("=X", f"={tmp_path}/run").replace("=Y", f"={tmp_path}/run") for a in argv]
    with pytest.raises(UserError) as error:
        _learning().main(argv)
    message = str(error.value)
    assert says.replace("{tmp}", str(tmp_path)) in message and "\n" not in message
    assert not (tmp_path / "out").exists() and (tmp_path / "file.txt").read_text() == "mine\n"
