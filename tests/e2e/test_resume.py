"""`decentral train --resume` continues with the run's own config; anything else it would change is refused.

One tiny run (2 iterations) is trained per module; each test resumes a copy of it (the CLI in-process).
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
import torch
import yaml
from conftest import one_line_error
from conftest import run_cli as cli

from decentral.errors import UserError
from decentral.assembly.run_identity import CHANGEABLE_ON_RESUME
from decentral.runners.resume import resume_point

REPO = Path(__file__).resolve().parents[2]
# Every hyperparameter below differs from configs/default.yaml, so a resume that fell back to it would show.
FIRST_RUN = ["--set", "env.num_envs=4", "--set", "ppo.num_steps_per_env=16", "--set", "ppo.num_mini_batches=2",
             "--set", "ppo.num_learning_epochs=1", "--set", "ppo.learning_rate=1e-3", "--set", "run.progress=false",
             "--set", "run.iterations=2", "--set", "run.save_interval=1", "--set", "env.max_cycles=60",
             "--set", "run.export=false"]  # no test here reads the exported policy; an export takes seconds


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("resume") / "run"
    result = cli("train", "--config", "configs/default.yaml", "--run-dir", str(run_dir), *FIRST_RUN)
    assert result.returncode == 0, result.stderr
    return run_dir


@pytest.fixture
def run_copy(trained, tmp_path) -> Path:
    return Path(shutil.copytree(trained, tmp_path / "run"))


def test_resume_keeps_the_runs_own_config_and_clears_stale_temp_files(run_copy):
    stale = run_copy / "exported" / ".policy.pt.x1y2z3.tmp"  # what a kill -9 during the export leaves
    stale.parent.mkdir(exist_ok=True)
    stale.write_bytes(b"half a policy")
    result = cli("train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=3")  # no --config
    assert result.returncode == 0, result.stderr
    assert "from model_2.pt (iteration 2)" in result.stdout + result.stderr
    saved = yaml.safe_load((run_copy / "config.yaml").read_text())
    assert saved["ppo"]["learning_rate"] == pytest.approx(1e-3) and saved["ppo"]["num_steps_per_env"] == 16
    assert saved["env"]["num_envs"] == 4 and saved["run"]["iterations"] == 3
    payload = torch.load(run_copy / "checkpoints" / "model_3.pt", weights_only=False)
    assert payload["iteration"] == 3 and payload["config"]["ppo"]["learning_rate"] == pytest.approx(1e-3)
    with (run_copy / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["iteration"]) for r in rows] == [0, 1, 2]
    # The resumed iteration used the run's rollout size (4 envs x 16 steps) and learning rate.
    assert [int(r["env_steps"]) for r in rows] == [64, 128, 192]
    assert float(rows[2]["learning_rate"]) == pytest.approx(1e-3)
    assert not stale.exists()


def test_resume_refuses_a_changed_hyperparameter_and_writes_nothing(run_copy):
    before = (run_copy / "config.yaml").read_bytes()
    message = one_line_error(cli("train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=4",
                                 "--set", "ppo.learning_rate=3e-4"))
    assert "`ppo.learning_rate` from 0.001 to 0.0003" in message and "run.iterations" in message
    # --config of another file is refused too: it changes the rollout size, among others.
    message = one_line_error(cli("train", "--run-dir", str(run_copy), "--resume", "--config", "configs/default.yaml"))
    assert "--config configs/default.yaml changes `env.num_envs` from 4 to 16" in message
    assert (run_copy / "config.yaml").read_bytes() == before
    assert sorted(p.name for p in (run_copy / "checkpoints").iterdir()) == ["best.json", "best.pt", "model_1.pt", "model_2.pt"]


def test_resume_accepts_repeating_the_runs_settings(run_copy):
    # The run's own config.yaml, or the original --config plus the same --set, changes nothing: allowed.
    point = resume_point(run_copy, run_copy / "config.yaml", ["run.iterations=5", "run.progress=true"])
    assert point.iteration == 2 and point.config.run.iterations == 5 and point.config.run.progress
    same = [a for a in FIRST_RUN if a != "--set"] + ["run.save_interval=7"]
    point = resume_point(run_copy, REPO / "configs" / "default.yaml", same)
    assert point.config.ppo.learning_rate == pytest.approx(1e-3) and point.config.run.save_interval == 7
    assert set(CHANGEABLE_ON_RESUME) >= {"run.iterations", "run.save_interval", "run.progress"}


def test_resume_below_the_checkpoint_iteration_is_an_error(run_copy):
    message = one_line_error(cli("train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=1"))
    assert "run.iterations 1 is below the 2 iterations" in message and "model_2.pt" in message


def test_unreadable_checkpoint_leaves_config_yaml_as_it_was(run_copy):
    before = (run_copy / "config.yaml").read_bytes()
    (run_copy / "checkpoints" / "model_2.pt").write_bytes(b"truncated")
    message = one_line_error(cli("train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=5"))
    assert "model_2.pt could not be read" in message
    assert (run_copy / "config.yaml").read_bytes() == before


def test_config_yaml_edited_by_hand_does_not_match_the_checkpoint(run_copy):
    path = run_copy / "config.yaml"
    path.write_text(path.read_text().replace("learning_rate: 0.001", "learning_rate: 0.0005"))
    with pytest.raises(UserError, match=r"config.yaml does not match the config model_2.pt was trained with: "
                                        r"`ppo.learning_rate` is 0.0005 there, 0.001 in the checkpoint"):
        resume_point(run_copy, None, [])
    path.unlink()  # without config.yaml the checkpoint's stored config is the run's config
    assert resume_point(run_copy, None, []).config.ppo.learning_rate == pytest.approx(1e-3)
