"""`decentral ablate` on tiny runs: reuse, budgets, config drift, validation; Ray gives what local gives.

The local ablations run in this process (`run_cli`: its runs are `decentral train` processes either way); the Ray
one and the check that local never imports Ray start their own interpreter.
"""

from __future__ import annotations

import pandas as pd
import pytest
from conftest import run_cli
from ablation_tiny import REPO, cli, metrics_without_time, write_ablation


@pytest.fixture(scope="module")
def local_ablation(tmp_path_factory):
    folder = tmp_path_factory.mktemp("local")
    spec = write_ablation(folder)
    out = folder / "out"
    result = run_cli("ablate", "--config", str(spec), "--out", str(out))
    assert result.returncode == 0, result.stderr
    return spec, out, result


def run_dirs(out):
    return sorted(p.parent for p in out.glob("*/seed_*/done.json"))


def test_local_ablation_writes_tables_figure_and_a_line_per_run(local_ablation):
    _, out, result = local_ablation
    for name in ("ablation.md", "ablation.csv", "ablation_vs_full.csv", "ablation_runs.csv", "ablation.png"):
        assert (out / name).is_file()
    assert len(run_dirs(out)) == 4
    lines = [line for line in result.stdout.splitlines() if line.startswith("[")]
    assert len(lines) == 4 and lines[-1].startswith("[4/4]") and "ETA" in lines[-1]
    assert all("final return" in line and "trained in" in line for line in lines)
    table = (out / "ablation.md").read_text()
    assert "| full | 2 |" in table and "| no_coordination | 2 |" in table and "Welch" in table
    runs = pd.read_csv(out / "ablation_runs.csv")
    assert len(runs) == 4 and runs["final_return"].notna().all()


def test_finished_runs_are_reused(local_ablation):
    spec, out, _ = local_ablation
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/seed_*/checkpoints/*.pt")}
    again = run_cli("ablate", "--config", str(spec), "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("finished earlier, reused") == 4 and "backend" not in again.stdout
    assert stamps == {p: p.stat().st_mtime_ns for p in out.glob("*/seed_*/checkpoints/*.pt")}


def test_the_local_backend_never_imports_ray(local_ablation):
    import subprocess
    import sys

    spec, out, _ = local_ablation
    code = ("import sys; from decentral.cli import main; "
            f"code = main(['ablate', '--config', {str(spec)!r}, '--out', {str(out)!r}]); "
            "assert 'ray' not in sys.modules, 'ray was imported'; sys.exit(code)")
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr


def test_a_smaller_budget_evaluates_the_longer_runs_at_that_budget(local_ablation, tmp_path):
    spec, out, _ = local_ablation
    result = run_cli("ablate", "--config", str(spec), "--out", str(out), "--budget", "64")
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("its first 1 of 2 iterations are used") == 4
    runs = pd.read_csv(out / "ablation_runs.csv")
    for _, run in runs.iterrows():
        first = pd.read_csv(f"{run['run_dir']}/metrics.csv").iloc[0]
        assert run["final_return"] == pytest.approx(first["mean_return"])
        assert run["budget_steps"] == 64
    assert "Budget 64 env steps" in (out / "ablation.md").read_text()


def test_a_run_folder_trained_with_another_config_is_an_error(local_ablation):
    spec, out, _ = local_ablation
    changed = spec.parent / "changed"
    changed.mkdir()
    (changed / "tiny.yaml").write_text((spec.parent / "tiny.yaml").read_text() + "ppo: {learning_rate: 0.001}\n"
                                       if "ppo:" not in (spec.parent / "tiny.yaml").read_text()
                                       else (spec.parent / "tiny.yaml").read_text().replace(
                                           "ppo: {", "ppo: {learning_rate: 0.001, "))
    (changed / "ablation.yaml").write_text(spec.read_text())
    result = run_cli("ablate", "--config", str(changed / "ablation.yaml"), "--out", str(out))
    assert result.returncode == 2
    assert "was trained with another config (`ppo.learning_rate`: 0.0003 there, 0.001 now)" in result.stderr
    assert result.stderr.strip().count("\n") == 0


def test_overlays_are_validated_completely_before_any_run_starts(tmp_path):
    spec = write_ablation(tmp_path, variants=f"  full: {{}}\n  bad: {{connectome.source: {tmp_path / 'missing'}}}\n")
    result = run_cli("ablate", "--config", str(spec), "--out", str(tmp_path / "out"))  # refused before any run
    assert result.returncode == 2 and result.stderr.strip().count("\n") == 0
    assert "variant `bad`" in result.stderr and "missing" in result.stderr
    assert not (tmp_path / "out").exists()
    spec.write_text(spec.read_text().replace("connectome.source", "brain.p_in").replace(
        str(tmp_path / "missing"), "1.5"))
    result = run_cli("ablate", "--config", str(spec), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "variant `bad`" in result.stderr and "`brain.p_in`" in result.stderr


def test_ablation_file_errors_name_the_key(tmp_path):
    spec = tmp_path / "ablation.yaml"
    spec.write_text("variants:\n  full: {}\n  bad: {brain.coordnation: none}\n")
    result = run_cli("ablate", "--config", str(spec), "--out", str(tmp_path / "out"))  # in-process: errors only
    assert result.returncode == 2
    assert "variant `bad`" in result.stderr and "did you mean `brain.coordination`" in result.stderr
    spec.write_text("budgt: 5\nvariants: {full: {}}\n")
    result = run_cli("ablate", "--config", str(spec))
    assert result.returncode == 2 and "did you mean `budget`" in result.stderr
    result = run_cli("ablate", "--config", str(spec), "--address", "auto")
    assert result.returncode == 2 and "--address and --cpus-per-run need --backend ray" in result.stderr


def test_shipped_ablation_file_is_valid():
    from decentral.ablation.spec import load_ablation

    spec = load_ablation(REPO / "configs" / "ablation_coordination.yaml")
    assert set(spec.variants) == {"full", "no_coordination", "rewired", "random", "rewired_all", "mlp_per_joint"}
    assert spec.seeds >= 5 and spec.budget >= 1_000_000


def test_ray_backend_gives_the_local_metrics_run_for_run(local_ablation, one_local_ray):
    pytest.importorskip("ray")
    spec, local_out, _ = local_ablation
    out = spec.parent / "ray_out"
    # One variant's two seeds on Ray (two runs at once, like the local ablation's --jobs 2) against the same runs
    # of the local ablation: what Ray could change (scheduling, processes, working folder) shows in any run.
    result = cli("ablate", "--config", str(spec), "--out", str(out), "--backend", "ray", "--variants", "full")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "on the ray backend" in result.stdout and result.stdout.count("trained in") == 2
    local_runs, ray_runs = [p for p in run_dirs(local_out) if p.parent.name == "full"], run_dirs(out)
    assert len(ray_runs) == 2
    assert [p.relative_to(local_out) for p in local_runs] == [p.relative_to(out) for p in ray_runs]
    for local_run, ray_run in zip(local_runs, ray_runs):
        pd.testing.assert_frame_equal(metrics_without_time(local_run), metrics_without_time(ray_run))


def test_a_ray_address_with_no_head_node_is_a_one_line_error(tmp_path):
    pytest.importorskip("ray")
    spec = write_ablation(tmp_path)
    result = run_cli("ablate", "--config", str(spec), "--out", str(tmp_path / "out"), "--backend", "ray",
                     "--address", "127.0.0.1:1")  # in-process: refused before Ray connects anywhere
    assert result.returncode == 2 and result.stderr.strip().count("\n") == 0
    assert "--address 127.0.0.1:1: no Ray head node answers there" in result.stderr


def test_backends_come_from_one_registry_and_follow_the_protocol(tmp_path):
    from decentral.ablation.backend import BACKENDS, Backend, BackendOptions, make_backend
    from decentral.errors import UserError

    assert list(BACKENDS) == ["local", "ray"]
    local = make_backend("local", BackendOptions(jobs=2, out=tmp_path))
    try:
        assert isinstance(local, Backend) and local.capacity == 2
    finally:
        local.close()
    with pytest.raises(UserError, match="unknown backend 'slurm'; expected one of local, ray"):
        make_backend("slurm", BackendOptions(jobs=1, out=tmp_path))
