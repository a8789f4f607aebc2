"""Run folders: one writer at a time (the lock), nothing overwritten unasked, checked checkpoints, and every other
bad input of issue 23 a one-line error (exit 2) before any work starts.

Most cases call the CLI's `main` in-process; the lock uses a second process where the process boundary matters.
One tiny run is trained once per module (`trained`) and copied where a test changes it.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from conftest import one_line_error as check_one_line_error
from conftest import run_cli

from decentral.cli import main

REPO = Path(__file__).resolve().parents[2]
TINY = ["--set", "env.num_envs=2", "--set", "ppo.num_steps_per_env=8", "--set", "ppo.num_mini_batches=1",
        "--set", "ppo.num_learning_epochs=1", "--set", "run.progress=false", "--set", "run.export=false",
        "--set", "brain.critic_hidden_dims=[16]", "--set", "run.iterations=2", "--set", "run.save_interval=1"]


def one_line_error(argv: list[str], *expected: str) -> str:
    """`decentral ARGV` (in-process) exits 2 with exactly one stderr line holding every `expected` text."""
    err = check_one_line_error(run_cli(*argv))
    for text in expected:
        assert text in err, err
    return err


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("trained") / "run"
    assert main(["train", "--run-dir", str(run), *TINY]) == 0
    return run


@pytest.fixture
def run_copy(trained, tmp_path) -> Path:
    target = tmp_path / "run"
    shutil.copytree(trained, target)
    (target / ".lock").unlink(missing_ok=True)
    return target


# -- the lock ------------------------------------------------------------------------------------------


def hold_lock(folder: Path) -> subprocess.Popen:
    """Another process that holds the folder's lock until its stdin closes."""
    code = ("import sys; from decentral.runners import run_lock; run_lock.acquire(sys.argv[1]); "
            "print('locked', flush=True); sys.stdin.read()")
    holder = subprocess.Popen([sys.executable, "-c", code, str(folder)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert holder.stdout.readline().strip() == "locked"
    return holder


def test_a_second_writer_fails_at_once_and_touches_nothing(run_copy, capsys):
    holder = hold_lock(run_copy)
    before = snapshot(run_copy)
    try:
        for argv in (["train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=3"],
                     ["train", "--run-dir", str(run_copy), "--force", *TINY],
                     ["evaluate", str(run_copy), "--episodes", "1"],
                     ["inspect", str(run_copy), "--episodes", "1"]):
            start = time.monotonic()
            one_line_error(argv, f"run folder {run_copy} is in use by process {holder.pid}")
            assert time.monotonic() - start < 20  # at once: no episode, no training step
        assert snapshot(run_copy) == before  # byte for byte, the lock file's text included
    finally:
        holder.communicate("")
    # Writing into another folder (--out) needs no lock.
    assert main(["evaluate", str(run_copy), "--episodes", "1", "--out", str(run_copy.parent / "elsewhere")]) == 0


def test_two_train_processes_into_one_folder(tmp_path, capsys):
    run = tmp_path / "run"
    first = subprocess.Popen([sys.executable, "-m", "decentral.cli", "train", "--run-dir", str(run), *TINY,
                              "--set", "run.iterations=100000"], cwd=REPO, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list((run / "checkpoints").glob("model_*.pt")):
            assert first.poll() is None and time.monotonic() < deadline, first.stderr.read() if first.poll() else ""
            time.sleep(0.2)
        one_line_error(["train", "--run-dir", str(run), "--force", *TINY, "--set", "run.seed=1"],
                       f"run folder {run} is in use by process {first.pid}")
    finally:
        first.send_signal(signal.SIGTERM)
        first.wait(timeout=120)
    assert first.returncode == 130  # interrupted by SIGTERM, with its checkpoint saved: the second never ran


def test_a_lock_left_by_a_killed_process_never_blocks(tmp_path):
    from decentral.runners import run_lock

    holder = hold_lock(tmp_path)
    holder.kill()
    holder.wait()
    with run_lock.locked(tmp_path):
        assert run_lock.holds(tmp_path)
    assert not run_lock.holds(tmp_path)


def test_stale_temp_files_of_a_live_writer_are_left_alone(run_copy, capsys):
    temp = run_copy / "checkpoints" / ".model_9.pt.abc.tmp"  # another writer's checkpoint being written
    temp.write_bytes(b"partial")
    holder = hold_lock(run_copy)
    try:
        one_line_error(["train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=3"],
                       "in use by")
        assert temp.read_bytes() == b"partial"
    finally:
        holder.communicate("")


# -- nothing overwritten unasked --------------------------------------------------------------------------


def test_a_fresh_train_into_a_non_empty_folder_refuses_and_force_starts_over(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.csv").write_text("iteration,mean_return\n0,1.0\n1,2.0\n")
    (run / "tensorboard").mkdir()
    (run / "tensorboard" / "events.old").write_text("old run")
    one_line_error(["train", "--run-dir", str(run), *TINY], f"run folder {run} is not empty", "--force")
    assert (run / "metrics.csv").read_text() == "iteration,mean_return\n0,1.0\n1,2.0\n"
    assert main(["train", "--run-dir", str(run), "--force", *TINY]) == 0
    assert not (run / "tensorboard" / "events.old").exists()
    rows = (run / "metrics.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["0", "1"] and rows[0].startswith("iteration,env_steps")


def test_a_fresh_train_into_a_folder_with_checkpoints_points_to_resume(run_copy, capsys):
    one_line_error(["train", "--run-dir", str(run_copy), *TINY], "already holds checkpoints", "--resume")


def test_a_run_shorter_than_its_schedule_says_so(trained):
    # The module's run: 2 iterations with the default schedule (knees from iteration 20) trained with a note.
    assert (trained / "checkpoints" / "model_2.pt").is_file()


def test_unreached_phase_note(tmp_path, capsys):
    assert main(["train", "--run-dir", str(tmp_path / "r"), *TINY, "--set", "run.iterations=1"]) == 0
    err = capsys.readouterr().err
    assert "warning: schedule phase 1 starts at iteration 20, at or after the last of 1 iteration" in err


def test_connectome_synth_does_not_overwrite_tables(tmp_path, capsys):
    out = tmp_path / "tables"
    out.mkdir()
    (out / "neurons.csv").write_text("bodyId\n1\n")
    one_line_error(["connectome", "synth", "--out", str(out)], f"{out} already holds tables", "--force")
    assert (out / "neurons.csv").read_text() == "bodyId\n1\n"
    assert main(["connectome", "synth", "--out", str(out), "--force"]) == 0
    assert (out / "neurons.csv").read_text() != "bodyId\n1\n"


# -- names and bounded inputs ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["", ".", "..", "../../x", "a/b"])
def test_run_names_are_plain_folder_names(name, capsys):
    one_line_error(["train", "--set", f"run.name={name}"], "`run.name`", "must be a plain folder name")


@pytest.mark.parametrize("override, expected", [
    ("env.num_envs=100000000", "`env.num_envs` in the default config is 100,000,000, above the limit of 4,096"),
    ("ppo.num_steps_per_env=1000000000", "above the limit of 100,000"),
    ("brain.critic_hidden_dims=[1000000000]", "at most 16,384 units"),
    ("brain.mlp_hidden_dims=[1000000000, 2]", "at most 16,384 units"),
    ("schedule.phases=[{start_iteration: 0, learn: []}]", "is empty: no agent would learn"),
])
def test_config_bounds(override, expected, capsys):
    one_line_error(["train", "--set", override], expected)


def test_a_schedule_given_to_a_single_agent_controller(capsys):
    one_line_error(["train", "--config", "configs/mlp_baseline.yaml", "--set",
                            "schedule.phases=[{start_iteration: 0, learn: [hip]}, {start_iteration: 5, learn: [all]}]"],
                   "the `mlp` controller is one agent")


def test_yaml_alias_bomb_and_deep_nesting_are_refused_quickly(tmp_path, capsys):
    bomb = tmp_path / "bomb.yaml"
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 10)]
    bomb.write_text("\n".join(lines) + "\nenv: {num_envs: *a9}\n")
    start = time.monotonic()
    one_line_error(["train", "--config", str(bomb)], "aliases expand to more than 100,000 values")
    assert time.monotonic() - start < 10
    deep = tmp_path / "deep.yaml"
    deep.write_text("[" * 50_000)
    one_line_error(["train", "--config", str(deep)], "nested deeper than 64 levels")


def test_an_error_quotes_at_most_about_200_characters_of_a_value(tmp_path, capsys):
    big = tmp_path / "big.yaml"
    anchors = ['&a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    anchors += [f"&a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 4)]  # 9**4 values, under the limit
    big.write_text(f"run: {{name: [{', '.join(anchors)}]}}\n")
    err = one_line_error(["train", "--config", str(big)], "`run.name` expects str")
    assert len(err) < 400, len(err)


def ablation_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "ablation.yaml"
    path.write_text(f"base: {REPO / 'configs/default.yaml'}\n{body}")
    return path


@pytest.mark.parametrize("body, expected", [
    ("budget: 32\nseeds: 100000000\nvariants: {full: {}}\n", "`seeds` of"),
    ("budget: .inf\nvariants: {full: {}}\n", "`budget` in"),
    ("budget: .nan\nvariants: {full: {}}\n", "`budget` in"),
    ("budget: 32\nthreshold: .nan\nvariants: {full: {}}\n", "`threshold` in"),
    ("budget: 32\nvariants: {'../../x': {}}\n", "variant name in"),
])
def test_ablation_file_bounds(tmp_path, body, expected, capsys):
    one_line_error(["ablate", "--config", str(ablation_file(tmp_path, body)), "--out", str(tmp_path / "o")],
                   expected)


def test_ablate_options_checked_first(tmp_path, capsys):
    spec = ablation_file(tmp_path, "budget: 32\nvariants: {full: {}}\n")
    one_line_error(["ablate", "--config", str(spec), "--backend", "ray", "--cpus-per-run", "inf"],
                   "--cpus-per-run must be a number in (0, 1024]")
    afile = tmp_path / "afile"
    afile.write_text("")
    one_line_error(["ablate", "--config", str(spec), "--out", str(afile)], f"ablation folder {afile}",
                   "is not a folder")


def test_ablate_does_not_reuse_a_trained_folder_without_its_config(run_copy, tmp_path, capsys):
    out = tmp_path / "ablation"
    folder = out / "full" / "seed_0"
    folder.parent.mkdir(parents=True)
    shutil.copytree(run_copy, folder)
    (folder / "config.yaml").unlink()
    spec = ablation_file(tmp_path, "budget: 16\nseeds: 1\nvariants: {full: {}}\n")
    one_line_error(["ablate", "--config", str(spec), "--out", str(out)],
                   f"run folder {folder} holds a trained run but no config.yaml")


def test_fractional_synapse_counts_are_refused(tmp_path, capsys):
    out = tmp_path / "tables"
    assert main(["connectome", "synth", "--out", str(out)]) == 0
    lines = (out / "connections.csv").read_text().splitlines()
    header = lines[0].split(",")
    first = lines[1].split(",")
    first[header.index("weight")] = "2.5"
    lines[1] = ",".join(first)
    (out / "connections.csv").write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    one_line_error(["connectome", "summary", "--source", str(out)], "2.5 is not a whole number")


# -- checkpoints ----------------------------------------------------------------------------------------


def damaged(run: Path, change) -> Path:
    path = run / "checkpoints" / "model_2.pt"
    payload = torch.load(path, weights_only=False)
    change(payload)
    target = run / "checkpoints" / "model_3.pt"
    torch.save(payload, target)
    return target


def _first_actor_tensor(payload) -> str:
    return next(iter(payload["algorithm"]["actor_state_dict"]))


@pytest.mark.parametrize("change, expected", [
    (lambda p: p.pop("config"), "missing config"),
    (lambda p: p.pop("controller_spec"), "missing controller_spec"),
    (lambda p: p["algorithm"].pop("actor_state_dict"), "must hold an `actor_state_dict`"),
    (lambda p: p.update(iteration="3"), "`iteration` must be an integer >= 0, got '3'"),
    (lambda p: p.update(controller_kind="mlp"), "does not match its config's brain.controller"),
    (lambda p: p["algorithm"]["actor_state_dict"][_first_actor_tensor(p)].fill_(float("nan")), "non-finite"),
    (lambda p: p["algorithm"]["actor_state_dict"].update(
        {_first_actor_tensor(p): torch.zeros(3, 1, 7)}), "needs ("),
])
def test_evaluate_names_what_is_wrong_with_a_checkpoint(run_copy, change, expected, capsys):
    path = damaged(run_copy, change)
    one_line_error(["evaluate", str(run_copy), "--checkpoint", str(path), "--episodes", "1"],
                   f"checkpoint {path}", expected)
    assert not (run_copy / "eval").exists()  # nothing written


def test_evaluate_refuses_another_runs_checkpoint(run_copy, trained, capsys):
    other = trained / "checkpoints" / "model_2.pt"
    one_line_error(["evaluate", str(run_copy), "--checkpoint", str(other), "--episodes", "1"],
                   f"checkpoint {other} is not in run folder {run_copy}")


def test_resume_refuses_a_stripped_checkpoint(run_copy, capsys):
    from decentral.pretrained import strip_checkpoint

    for path in (run_copy / "checkpoints").glob("model_*.pt"):
        strip_checkpoint(path, path)
    config = (run_copy / "config.yaml").read_bytes()
    one_line_error(["train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=3"],
                   "is stripped", "start a new run with --run-dir")
    assert (run_copy / "config.yaml").read_bytes() == config


def test_resume_refuses_a_newest_checkpoint_of_another_controller(run_copy, capsys):
    def other_controller(payload):
        payload["controller_kind"] = "mlp_per_joint"
        payload["config"]["brain"]["controller"] = "mlp_per_joint"

    damaged(run_copy, other_controller)
    (run_copy / "config.yaml").unlink()
    one_line_error(["train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=4"],
                   "holds a `mlp_per_joint` controller", "`decentral` run (its first checkpoint model_1.pt)")


def test_resume_refuses_a_garbage_metrics_row_before_writing(run_copy, capsys):
    with (run_copy / "metrics.csv").open("a") as f:
        f.write("garbage,row\n")
    before = snapshot(run_copy)
    one_line_error(["train", "--run-dir", str(run_copy), "--resume", "--set", "run.iterations=3"],
                   "metrics.csv line 4 is not a metrics row")
    after = snapshot(run_copy)
    after.pop(".lock", None), before.pop(".lock", None)
    assert after == before


# -- evaluate / inspect: checked before the episodes -----------------------------------------------------


def test_evaluate_seed_must_be_valid(run_copy, capsys):
    one_line_error(["evaluate", str(run_copy), "--seed", "-1"], "--seed must be in [0, 2**32 - 1]")
    one_line_error(["evaluate", str(run_copy), "--seed", str(2**32 - 1), "--episodes", "2"], "--seed")


def test_evaluate_out_that_cannot_be_written(run_copy, tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("")
    one_line_error(["evaluate", str(run_copy), "--out", str(afile)], f"evaluation folder {afile}")
    one_line_error(["evaluate", str(run_copy), "--out", "/proc/decentral-eval"],
                   "evaluation folder /proc/decentral-eval")


def test_inspect_with_a_file_named_inspect(run_copy, capsys):
    (run_copy / "inspect").write_text("not a folder")
    start = time.monotonic()
    one_line_error(["inspect", str(run_copy), "--episodes", "1"], f"inspection folder {run_copy / 'inspect'}")
    assert time.monotonic() - start < 20
