"""`decentral train`: run folder contents and --resume (in-process), Ctrl-C and a killed run (subprocesses: the
process boundary is the point there)."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from conftest import run_cli

REPO = Path(__file__).resolve().parents[2]
TINY = ["--set", "env.num_envs=4", "--set", "env.max_cycles=60", "--set", "ppo.num_steps_per_env=16", "--set", "ppo.num_mini_batches=2",
        "--set", "ppo.num_learning_epochs=1", "--set", "run.progress=false",
        "--set", "schedule.phases=[{start_iteration: 0, learn: [hip]}, {start_iteration: 2, learn: [all]}]"]


def train(run_dir: Path, *extra: str, config: str = "configs/default.yaml"):
    return run_cli("train", "--config", config, "--run-dir", str(run_dir), *TINY, *extra)


def iterations_logged(run_dir: Path) -> list[int]:
    with (run_dir / "metrics.csv").open() as f:
        return [int(row["iteration"]) for row in csv.DictReader(f)]


def test_train_writes_run_folder_and_resume_continues(tmp_path):
    run_dir = tmp_path / "run"
    result = train(run_dir, "--set", "run.iterations=3", "--set", "run.save_interval=2")
    assert result.returncode == 0, result.stderr
    assert (run_dir / "config.yaml").is_file()
    assert sorted(p.name for p in (run_dir / "checkpoints").glob("*.pt")) == ["best.pt", "model_2.pt", "model_3.pt"]
    policy = torch.jit.load(str(run_dir / "exported" / "policy.pt"))
    spec = torch.load(run_dir / "checkpoints" / "model_3.pt", weights_only=False)["controller_spec"]
    obs_dim = sum(net["n_inputs"] for net in spec["networks"])
    hidden = sum(net["n_nodes"] for net in spec["networks"])
    actions, new_hidden = policy(torch.zeros(1, obs_dim), torch.zeros(1, hidden))
    assert actions.shape == (1, 4) and new_hidden.shape == (1, hidden)
    assert any((run_dir / "tensorboard").iterdir())
    assert iterations_logged(run_dir) == [0, 1, 2]
    assert "phase 1 (from iteration 2 = env step 128)" in result.stdout + result.stderr  # the phase change is logged

    # Training again into the same folder without --resume is refused, nothing is overwritten.
    again = train(run_dir, "--set", "run.iterations=3")
    assert again.returncode == 2 and "--resume" in again.stderr

    resumed = train(run_dir, "--set", "run.iterations=5", "--set", "run.save_interval=2", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert "from model_3.pt (iteration 3)" in resumed.stdout + resumed.stderr
    assert iterations_logged(run_dir) == [0, 1, 2, 3, 4]
    payload = torch.load(run_dir / "checkpoints" / "model_5.pt", weights_only=False)
    assert payload["iteration"] == 5 and payload["phase"] == 1


def test_the_resolved_config_alone_reproduces_the_run(tmp_path):
    first = tmp_path / "a"
    assert train(first, "--set", "run.iterations=1", "--set", "run.export=false").returncode == 0
    second = tmp_path / "b"
    result = subprocess.run([sys.executable, "-m", "decentral.cli", "train", "--config", str(first / "config.yaml"),
                             "--run-dir", str(second)], cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    a = torch.load(first / "checkpoints" / "model_1.pt", weights_only=False)["algorithm"]["actor_state_dict"]
    b = torch.load(second / "checkpoints" / "model_1.pt", weights_only=False)["algorithm"]["actor_state_dict"]
    for key in a:
        torch.testing.assert_close(a[key], b[key])


def _wait_for(path: Path, process: subprocess.Popen, timeout: float = 300) -> None:
    deadline = time.time() + timeout
    while not path.exists():
        if process.poll() is not None:
            raise AssertionError(f"training exited early: {process.stderr.read()}")
        if time.time() > deadline:
            raise AssertionError(f"{path} never appeared")
        time.sleep(0.2)


def _start(run_dir: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "decentral.cli", "train", "--config", "configs/default.yaml", "--run-dir",
               str(run_dir), *TINY, "--set", "run.iterations=1000", "--set", "run.save_interval=2",
               "--set", "run.export=false"]
    return subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_killed_run_resumes_from_its_last_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    process = _start(run_dir)
    _wait_for(run_dir / "checkpoints" / "model_2.pt", process)
    process.kill()  # SIGKILL: no chance to save anything more
    process.wait()
    last = max(int(p.stem.split("_")[1]) for p in (run_dir / "checkpoints").glob("model_*.pt"))
    for checkpoint in (run_dir / "checkpoints").glob("model_*.pt"):  # none is half-written
        assert torch.load(checkpoint, weights_only=False)["iteration"] == int(checkpoint.stem.split("_")[1])
    resumed = train(run_dir, "--set", f"run.iterations={last + 1}", "--set", "run.export=false", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert f"(iteration {last})" in resumed.stdout + resumed.stderr
    assert iterations_logged(run_dir) == list(range(last + 1))
    assert not list((run_dir / "checkpoints").glob(".*.tmp"))  # a temp file the kill left behind is cleared


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
def test_ctrl_c_saves_a_checkpoint_before_exit(tmp_path):
    run_dir = tmp_path / "run"
    process = _start(run_dir)
    _wait_for(run_dir / "checkpoints" / "model_2.pt", process)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=300)
    assert process.returncode == 130, stderr
    assert "interrupted: saved" in stdout + stderr
    saved = max(int(p.stem.split("_")[1]) for p in (run_dir / "checkpoints").glob("model_*.pt"))
    assert saved >= 2
    assert iterations_logged(run_dir)[-1] == saved - 1


def test_missing_resume_checkpoint_is_a_clear_error(tmp_path):
    result = train(tmp_path / "nothing", "--resume")
    assert result.returncode == 2
    assert "no checkpoint in" in result.stderr and "Traceback" not in result.stderr


def test_train_without_a_config_works_from_any_folder(tmp_path):
    # The defaults come with the package (configs/default.yaml only repeats them), so `decentral train` works
    # after `pip install` from a folder that has no configs/.
    out = run_cli("train", "--run-dir", "fresh", *TINY, "--set", "run.iterations=1", "--set", "run.eval_interval=0",
                  "--set", "run.export=false", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "fresh" / "checkpoints" / "model_1.pt").is_file()
    assert (tmp_path / "fresh" / "config.yaml").is_file()
