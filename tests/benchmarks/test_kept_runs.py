"""Kept (stripped) run folders: `metrics.csv.gz` and compacted checkpoints, read wherever a run's metrics are read,
byte-stable, and the conversion of folders kept before (`benchmarks/results/compact_kept_runs.py`)."""

from __future__ import annotations

import gzip
import io
import zipfile
from pathlib import Path

import pandas as pd
import pytest
import torch
from benchmark_scripts import benchmark_script

from decentral.assembly.checkpoint import save_checkpoint
from decentral.errors import UserError
from decentral.evaluation.training_evaluations import metrics_file, read_metrics
from decentral.pretrained import (KEPT_METRICS, compact_checkpoint, compact_run_folder, kept_metrics_column,
                                  strip_run_folder, thin_metrics)

METRICS = "iteration,env_steps,mean_return,eval_return\n" + "".join(
    f"{i},{2048 * (i + 1)},{i * 1.5:.4f},{'' if i % 2 else i}\n" for i in range(200))


def _run(folder: Path) -> Path:
    (folder / "checkpoints").mkdir(parents=True)
    (folder / "config.yaml").write_text("run:\n  seed: 0\n")
    (folder / "metrics.csv").write_text(METRICS)
    torch.manual_seed(0)
    payload = {"iteration": 199, "config": {"run": {"seed": 0}}, "controller_spec": {"agents": list(range(300))},
               "algorithm": {"actor_state_dict": {"w": torch.zeros(2000), "v": torch.randn(50)},
                             "critic_state_dict": {"c": torch.randn(1000)}, "optimizer_state_dict": {}}}
    save_checkpoint(folder / "checkpoints" / "model_199.pt", payload)
    return folder


def test_a_kept_run_has_compressed_metrics_and_compacted_checkpoints_read_as_before(tmp_path):
    run = _run(tmp_path / "run")
    kept = strip_run_folder(run, tmp_path / "kept" / "seed_0")
    assert not (kept / "metrics.csv").exists() and metrics_file(kept) == kept / "metrics.csv.gz"
    assert gzip.decompress((kept / "metrics.csv.gz").read_bytes()).decode() == METRICS
    assert read_metrics(kept).equals(read_metrics(run))
    checkpoint = kept / "checkpoints" / "model_199.pt"
    with zipfile.ZipFile(checkpoint) as archive:
        assert {r.compress_type for r in archive.infolist()} == {zipfile.ZIP_DEFLATED}
    loaded = torch.load(checkpoint, map_location="cpu", weights_only=False)
    assert torch.equal(loaded["algorithm"]["actor_state_dict"]["v"],
                       torch.load(run / "checkpoints" / "model_199.pt", weights_only=False)["algorithm"]
                       ["actor_state_dict"]["v"])
    assert "critic_state_dict" not in loaded["algorithm"]
    # Byte-stable: keeping the same run again, or keeping the kept folder itself, writes the same bytes.
    again = strip_run_folder(run, tmp_path / "again" / "seed_0")
    rekept = strip_run_folder(kept, tmp_path / "rekept" / "seed_0")
    for name in ("metrics.csv.gz", "checkpoints/model_199.pt"):
        assert (again / name).read_bytes() == (kept / name).read_bytes() == (rekept / name).read_bytes(), name
    before = checkpoint.read_bytes()
    compact_checkpoint(checkpoint)
    assert checkpoint.read_bytes() == before  # compacting a compacted checkpoint changes nothing


def test_a_folder_kept_before_is_converted_in_place_and_reads_the_same(tmp_path, capsys):
    old = _run(tmp_path / "results" / "study" / "runs" / "full" / "seed_0")
    stored = old / "checkpoints" / "model_199.pt"
    plain = pd.read_csv(old / "metrics.csv")
    payload = torch.load(stored, weights_only=False)
    size = stored.stat().st_size
    sizes = compact_run_folder(old)
    assert set(sizes) == {"metrics.csv", "checkpoints/model_199.pt"}
    assert sizes["metrics.csv"][1] < sizes["metrics.csv"][0] / 2 and stored.stat().st_size < size
    assert not (old / "metrics.csv").exists() and read_metrics(old).equals(plain)
    assert torch.equal(torch.load(stored, weights_only=False)["algorithm"]["critic_state_dict"]["c"],
                       payload["algorithm"]["critic_state_dict"]["c"])
    script = benchmark_script("results/compact_kept_runs")
    assert script.main([str(tmp_path / "results")]) == 0  # nothing left to do
    assert "1 kept run folders, 0 converted" in capsys.readouterr().out


def test_a_metrics_file_without_rows_or_readable_text_is_a_one_line_error(tmp_path):
    (tmp_path / "metrics.csv").write_text("iteration,env_steps,mean_return\n")
    with pytest.raises(UserError, match="metrics.csv has a header but no rows"):
        read_metrics(tmp_path)
    (tmp_path / "metrics.csv").unlink()
    (tmp_path / "metrics.csv.gz").write_bytes(b"not gzip")
    with pytest.raises(UserError, match=r"metrics.csv.gz could not be read as a training run's metrics"):
        read_metrics(tmp_path)
    (tmp_path / "metrics.csv.gz").write_bytes(gzip.compress(b"iteration,env_steps,mean_return\n0,2048,1.5\n"))
    assert read_metrics(tmp_path)["mean_return"].tolist() == [1.5]
    (tmp_path / "metrics.csv.gz").unlink()
    with pytest.raises(UserError, match="has no metrics.csv or metrics.csv.gz"):
        read_metrics(tmp_path)


def test_a_kept_curve_keeps_only_the_read_columns_every_row_and_each_cell_as_logged(tmp_path):
    text = ("iteration,env_steps,steps_per_s,mean_return,loss.entropy,shaped_return.hip_0,loss.value,eval_return,"
            "eval_gait.alternating,teacher_weight\n" + "".join(
                f"{i},{2048 * (i + 1)},2359.25,{i * 0.1234567:.6g},1.08818,-42.4549,62.4513,"
                f"{'' if i % 50 else 21.6506},{'' if i % 50 else 0.0},0.99{i}\n" for i in range(120)))
    thinned = thin_metrics(text)
    assert thinned.splitlines()[0] == ("iteration,env_steps,mean_return,shaped_return.hip_0,loss.value,eval_return,"
                                       "eval_gait.alternating,teacher_weight")
    assert len(thinned.splitlines()) == 121 and thinned.splitlines()[51] == "50,104448,6.17284,-42.4549,62.4513," \
        "21.6506,0.0,0.9950"
    assert thin_metrics(thinned) == thinned
    run = _run(tmp_path / "run")
    (run / "metrics.csv").write_text(text)
    kept = strip_run_folder(run, tmp_path / "kept")
    assert gzip.decompress((kept / KEPT_METRICS).read_bytes()).decode() == thinned
    # An old kept run with every column compressed is thinned in place, and then left alone.
    old = tmp_path / "old"
    old.mkdir()
    (old / "checkpoints").mkdir()
    (old / KEPT_METRICS).write_bytes(gzip.compress(text.encode()))
    assert set(compact_run_folder(old)) == {KEPT_METRICS}
    assert gzip.decompress((old / KEPT_METRICS).read_bytes()).decode() == thinned
    assert compact_run_folder(old) == {}


def test_a_compacted_checkpoint_holds_the_actor_in_one_storage_per_dtype_and_loads_equal(tmp_path):
    torch.manual_seed(0)
    module = torch.nn.Sequential(torch.nn.Linear(12, 8), torch.nn.Linear(8, 4), torch.nn.BatchNorm1d(4))
    state = module.state_dict()  # float tensors and BatchNorm's int64 count
    path = tmp_path / "model_3.pt"
    save_checkpoint(path, {"iteration": 3, "controller_spec": {"edges": [(i, i + 1, 0.5) for i in range(500)]},
                           "algorithm": {"actor_state_dict": state}})
    size = path.stat().st_size
    compact_checkpoint(path)
    assert path.stat().st_size < size / 2
    with zipfile.ZipFile(path) as archive:
        storages = [r.filename for r in archive.infolist() if "/data/" in r.filename]
    assert len(storages) == 2  # float32 and int64
    loaded = torch.load(path, weights_only=False)["algorithm"]["actor_state_dict"]
    assert list(loaded) == list(state) and all(torch.equal(loaded[k], state[k]) for k in state)
    assert all(loaded[k].dtype == state[k].dtype and loaded[k].shape == state[k].shape for k in state)
    assert loaded._metadata == state._metadata
    copy = torch.nn.Sequential(torch.nn.Linear(12, 8), torch.nn.Linear(8, 4), torch.nn.BatchNorm1d(4))
    copy.load_state_dict(loaded)
    assert all(torch.equal(a, b) for a, b in zip(copy.state_dict().values(), state.values()))
    before = path.read_bytes()
    compact_checkpoint(path)
    assert path.read_bytes() == before


def test_the_kept_runs_under_benchmarks_results_are_thinned():
    results = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
    curves = sorted(p for p in results.rglob(KEPT_METRICS) if (p.parent / "checkpoints").is_dir())
    assert len(curves) > 100
    for curve in curves:
        with gzip.open(curve, "rt") as file:
            header = file.readline().strip().split(",")
        assert all(map(kept_metrics_column, header)), (curve, [c for c in header if not kept_metrics_column(c)])


def test_a_kept_run_keeps_the_cached_evaluations_of_its_kept_checkpoints_only(tmp_path):
    run = _run(tmp_path / "run")
    (run / "checkpoints" / "best.json").write_text('{"iteration": 150, "mean_return": 1.0}')
    (run / "fresh_eval").mkdir()
    names = ["best_150_7000000_100_gait2.json", "model_199_199_7000000_100_gait2.json",  # the kept checkpoints'
             "best_100_7000000_100_gait2.json", "model_120_120_7000000_100_gait2.json"]  # an earlier best, a final
    for name in names:
        (run / "fresh_eval" / name).write_text("{}")
    kept = strip_run_folder(run, tmp_path / "kept" / "seed_0")
    assert sorted(p.name for p in (kept / "fresh_eval").iterdir()) == sorted(names[:2])
