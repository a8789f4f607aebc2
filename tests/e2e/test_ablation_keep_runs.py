"""`ablate --keep-runs DIR`: a study's finished runs kept as stripped run folders that `ablate --out DIR` reuses."""

from ablation_tiny import write_ablation
from conftest import run_cli


def test_kept_runs_are_small_and_ablate_reuses_them_like_its_own(tmp_path):
    spec = write_ablation(tmp_path / "spec", iterations=2, seeds=1, jobs=1,
                          variants="  full: {run.eval_episodes: 1}\n")
    kept = tmp_path / "kept"
    first = run_cli("ablate", "--config", spec, "--out", tmp_path / "ablation", "--keep-runs", kept)
    assert first.returncode == 0, first.stderr
    assert "kept 1 runs" in first.stdout
    run = kept / "full" / "seed_0"
    assert {p.name for p in (run / "checkpoints").iterdir()} == {"best.pt", "best.json", "model_2.pt"}
    assert not (run / "tensorboard").exists()
    again = run_cli("ablate", "--config", spec, "--out", kept)
    assert again.returncode == 0, again.stderr
    assert "finished earlier, reused" in again.stdout and ": training " not in again.stdout + again.stderr
    assert (kept / "ablation.md").is_file()
