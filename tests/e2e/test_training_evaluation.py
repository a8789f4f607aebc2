"""Evaluation during training, `checkpoints/best.pt`, and `--checkpoint best|latest|N|PATH`.

The CLI runs in-process (`decentral.cli.main`): what is checked here is what the commands write and print,
not the process boundary.
"""

from __future__ import annotations

import json
import math
import shutil

import pandas as pd
import pytest
import torch

from decentral.cli import main
from decentral.assembly.training_evaluation import EVAL_COLUMNS

TINY = ["--set", "env.num_envs=4", "--set", "ppo.num_steps_per_env=16", "--set", "ppo.num_mini_batches=2",
        "--set", "ppo.num_learning_epochs=1", "--set", "run.progress=false", "--set", "env.max_cycles=60",
        "--set", "run.export=false", "--set", "run.eval_episodes=2", "--set", "run.save_interval=2"]
TIMING = ("steps_per_s", "collect_s", "learn_s")


def train(run_dir, *extra) -> int:
    return main(["train", "--config", "configs/default.yaml", "--run-dir", str(run_dir), *TINY, *extra])


@pytest.fixture(scope="module")
def evaluated_run(tmp_path_factory):
    """5 iterations, evaluated after 2, 4 and 5 (the end); checkpoints at 2, 4 and 5."""
    run_dir = tmp_path_factory.mktemp("eval") / "run"
    assert train(run_dir, "--set", "run.iterations=5", "--set", "run.eval_interval=2") == 0
    return run_dir


def test_evaluation_columns_on_the_right_iterations(evaluated_run):
    metrics = pd.read_csv(evaluated_run / "metrics.csv")
    assert list(metrics.columns[-len(EVAL_COLUMNS):]) == list(EVAL_COLUMNS)
    evaluated = metrics.loc[metrics["eval_return"].notna(), "iteration"].tolist()
    assert evaluated == [1, 3, 4]  # rows of iterations 1, 3, 4 = the policy after 2, 4 and 5 iterations
    assert (metrics.loc[metrics["eval_return"].notna(), "eval_length"] > 0).all()
    assert metrics.loc[metrics["eval_return"].isna(), list(EVAL_COLUMNS)].isna().all().all()


def test_best_checkpoint_records_the_highest_evaluation(evaluated_run):
    metrics = pd.read_csv(evaluated_run / "metrics.csv").dropna(subset=["eval_return"])
    best_row = metrics.loc[metrics["eval_return"].idxmax()]
    record = json.loads((evaluated_run / "checkpoints" / "best.json").read_text())
    assert record["iteration"] == int(best_row["iteration"]) + 1
    assert math.isclose(record["mean_return"], best_row["eval_return"], rel_tol=1e-5)
    payload = torch.load(evaluated_run / "checkpoints" / "best.pt", weights_only=False)
    assert payload["iteration"] == record["iteration"] and payload["evaluation"]["mean_return"] == record["mean_return"]
    same = torch.load(evaluated_run / "checkpoints" / f"model_{record['iteration']}.pt", weights_only=False)
    for name, tensor in same["algorithm"]["actor_state_dict"].items():  # best.pt is that iteration's checkpoint
        assert torch.equal(tensor, payload["algorithm"]["actor_state_dict"][name]), name


def test_fresh_evaluate_of_best_equals_its_recorded_figures(evaluated_run, tmp_path, capsys):
    record = json.loads((evaluated_run / "checkpoints" / "best.json").read_text())
    out = tmp_path / "eval"
    code = main(["evaluate", str(evaluated_run), "--checkpoint", "best", "--episodes", str(record["episodes"]),
                 "--seed", str(record["seed"]), "--out", str(out)])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["returns"] == record["returns"]
    assert math.isclose(summary["mean_return"], record["mean_return"], rel_tol=1e-9)
    assert summary["falls"] == record["falls"] and summary["iteration"] == record["iteration"]
    assert summary["checkpoint_choice"].startswith(f"best.pt (iteration {record['iteration']})")
    assert "checkpoint best.pt" in capsys.readouterr().out


def test_evaluation_does_not_change_training(evaluated_run, tmp_path):
    off = tmp_path / "off"
    assert train(off, "--set", "run.iterations=5", "--set", "run.eval_interval=0") == 0
    with_eval, without = pd.read_csv(evaluated_run / "metrics.csv"), pd.read_csv(off / "metrics.csv")
    training = [c for c in without.columns if c not in EVAL_COLUMNS and c not in TIMING]
    assert len(training) > 15
    pd.testing.assert_frame_equal(with_eval[training], without[training])
    assert without["eval_return"].isna().all() and not (off / "checkpoints" / "best.pt").exists()
    a = torch.load(evaluated_run / "checkpoints" / "model_5.pt", weights_only=False)["algorithm"]["actor_state_dict"]
    b = torch.load(off / "checkpoints" / "model_5.pt", weights_only=False)["algorithm"]["actor_state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("controller", ["decentral", "mlp_per_joint", "mlp"])
def test_every_controller_trains_the_same_with_evaluation_on_and_off(tmp_path, controller):
    # The evaluator builds an actor of its own; building one draws weights from torch's RNG (the MLPs do), so it
    # is built inside the RNG guard, like every evaluation.
    runs = {}
    for name, interval in (("on", "1"), ("off", "0")):
        assert train(tmp_path / name, "--set", "run.iterations=2", "--set", f"run.eval_interval={interval}",
                     "--set", f"brain.controller={controller}") == 0
        runs[name] = pd.read_csv(tmp_path / name / "metrics.csv")
    training = [c for c in runs["off"].columns if c not in EVAL_COLUMNS and c not in TIMING]
    pd.testing.assert_frame_equal(runs["on"][training], runs["off"][training])
    assert runs["on"]["eval_return"].notna().all()


@pytest.mark.parametrize("choice, iteration, reason", [
    (None, "best", "the default where a run has one"),
    ("best", "best", "asked for"),
    ("latest", 5, "the latest checkpoint, asked for"),
    ("2", 2, "model_2.pt (iteration 2): asked for"),
])
def test_checkpoint_choices(evaluated_run, choice, iteration, reason):
    from decentral.assembly.checkpoint_choice import choose_checkpoint

    chosen = choose_checkpoint(evaluated_run, choice)
    best = json.loads((evaluated_run / "checkpoints" / "best.json").read_text())["iteration"]
    assert chosen.payload["iteration"] == (best if iteration == "best" else iteration)
    assert reason in chosen.reason
    by_path = choose_checkpoint(evaluated_run, str(chosen.path))
    assert by_path.path == chosen.path and "the given file" in by_path.reason


def test_run_without_best_falls_back_to_latest_and_says_so(evaluated_run, tmp_path, capsys):
    old = tmp_path / "old"
    shutil.copytree(evaluated_run, old)
    (old / "checkpoints" / "best.pt").unlink()
    code = main(["evaluate", str(old), "--checkpoint", "best", "--episodes", "1", "--out", str(tmp_path / "e")])
    captured = capsys.readouterr()
    assert code == 0
    assert "no checkpoints/best.pt" in captured.err and "using the latest" in captured.err
    assert "checkpoint model_5.pt (iteration 5): the latest checkpoint, because" in captured.out
    assert main(["evaluate", str(old), "--episodes", "1", "--out", str(tmp_path / "e")]) == 0
    assert "the default where a run has no best.pt" in capsys.readouterr().out


@pytest.mark.parametrize("value, expected", [
    ("bestest", "--checkpoint 'bestest': expected best, latest, an iteration number or a checkpoint file"),
    ("7", "--checkpoint 7: "),
    ("nowhere/model_3.pt", "--checkpoint nowhere/model_3.pt: checkpoint file not found"),
])
def test_bad_checkpoint_choice_is_one_line(evaluated_run, tmp_path, capsys, value, expected):
    out = tmp_path / "eval"
    assert main(["evaluate", str(evaluated_run), "--checkpoint", value, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and err.count("\n") == 0
    assert not (out / "summary.json").exists()
    if value == "7":
        assert "it has 3: iterations 2, 4, 5" in err


def test_best_survives_resume_and_a_kill_between_evaluation_and_checkpoint(evaluated_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(evaluated_run, run_dir)
    best_before = json.loads((run_dir / "checkpoints" / "best.json").read_text())
    # What a kill -9 after the evaluation at iteration 5 but before model_5.pt was written leaves on disk
    # (best.pt is written first): resume continues from model_4.pt, best.pt holds the evaluation of iteration 5's
    # policy. Make it the best so far whatever its return was, so that keeping it is visible.
    best = torch.load(run_dir / "checkpoints" / "best.pt", weights_only=False)
    best["evaluation"]["mean_return"] = 1e6
    torch.save(best, run_dir / "checkpoints" / "best.pt")
    (run_dir / "checkpoints" / "model_5.pt").unlink()
    assert train(run_dir, "--set", "run.iterations=8", "--set", "run.eval_interval=2", "--resume") == 0
    kept = torch.load(run_dir / "checkpoints" / "best.pt", weights_only=False)
    assert kept["iteration"] == best_before["iteration"] and kept["evaluation"]["mean_return"] == 1e6
    metrics = pd.read_csv(run_dir / "metrics.csv")
    assert metrics["iteration"].tolist() == list(range(8))  # iteration 4 redone once
    assert metrics.loc[metrics["eval_return"].notna(), "iteration"].tolist() == [1, 3, 5, 7]


def test_resume_replaces_best_when_a_later_evaluation_beats_it(evaluated_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(evaluated_run, run_dir)
    best = torch.load(run_dir / "checkpoints" / "best.pt", weights_only=False)
    best["evaluation"]["mean_return"] = -1e6  # any evaluation beats it
    torch.save(best, run_dir / "checkpoints" / "best.pt")
    assert train(run_dir, "--set", "run.iterations=6", "--set", "run.eval_interval=2", "--resume") == 0
    record = json.loads((run_dir / "checkpoints" / "best.json").read_text())
    assert record["iteration"] == 6 and record["mean_return"] > -1e6


def test_metrics_of_an_older_run_gain_the_evaluation_columns(tmp_path):
    from decentral.runners.metrics import MetricsLogger

    (tmp_path / "metrics.csv").write_text("iteration,mean_return\n0,1.5\n1,2.5\n")
    logger = MetricsLogger(tmp_path, tensorboard=False)
    logger.log({"iteration": 2, "mean_return": 3.5, "eval_return": 10.0})
    table = pd.read_csv(tmp_path / "metrics.csv")
    assert table.columns.tolist() == ["iteration", "mean_return", "eval_return"]
    assert table["mean_return"].tolist() == [1.5, 2.5, 3.5] and table["eval_return"].tolist()[2] == 10.0
    assert table["eval_return"].isna().tolist() == [True, True, False]


def test_best_by_ranks_alternating_evaluations_first():
    from decentral.assembly.training_evaluation import best_in_metrics

    metrics = pd.DataFrame({"iteration": [0, 49, 99, 149, 199],
                            "eval_return": [float("nan"), 300.0, 250.0, 280.0, 250.0],
                            "eval_gait.alternating": [float("nan"), 0.0, 1.0, 0.0, 1.0]})
    assert best_in_metrics(metrics, "return") == 50
    assert best_in_metrics(metrics, "alternating") == 100  # the better alternating one; a tie keeps the earlier
    assert best_in_metrics(metrics.assign(**{"eval_gait.alternating": 0.0}), "alternating") == 50
    assert best_in_metrics(metrics.iloc[:1], "return") is None


def test_runner_keeps_the_best_alternating_evaluation(tmp_path, monkeypatch):
    """`run.best_by: alternating` in the runner: only the evaluation after 2 iterations is made to alternate (a
    tiny run's gait never does), so it is best.pt whatever the returns, and the rule re-applied to metrics.csv
    agrees."""
    import decentral.evaluation.during_training as during_training
    from decentral.assembly.training_evaluation import best_in_metrics

    real, calls = during_training.flat_gait, []

    def first_alternates(summary):
        row = real(summary)
        calls.append(row)
        row["alternating"] = 1.0 if len(calls) == 1 else 0.0
        return row

    monkeypatch.setattr(during_training, "flat_gait", first_alternates)
    run_dir = tmp_path / "run"
    assert train(run_dir, "--set", "run.iterations=5", "--set", "run.eval_interval=2",
                 "--set", "run.best_by=alternating") == 0
    assert len(calls) == 3
    record = json.loads((run_dir / "checkpoints" / "best.json").read_text())
    assert record["iteration"] == 2 and record["gait"]["alternating"] == 1.0
    assert best_in_metrics(pd.read_csv(run_dir / "metrics.csv"), "alternating") == 2


def test_best_by_return_agrees_with_metrics(evaluated_run):
    from decentral.assembly.training_evaluation import best_in_metrics

    record = json.loads((evaluated_run / "checkpoints" / "best.json").read_text())
    assert best_in_metrics(pd.read_csv(evaluated_run / "metrics.csv"), "return") == record["iteration"]


def test_a_best_pt_from_before_the_gait_measures_ranks_as_not_alternating():
    from decentral.assembly.training_evaluation import best_key

    old = {"mean_return": 250.0}  # best.pt's evaluation entry before the gait columns existed
    assert best_key(old, "alternating") == (False, 250.0) and best_key(old, "return") == (250.0,)
    assert best_key({"mean_return": 100.0, "gait": {"alternating": 1.0}}, "alternating") > best_key(old, "alternating")
