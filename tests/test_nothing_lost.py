"""Issue 37: nothing lost, nothing mistaken for something else.

One test (or a few) per class of case: names are names (never a path that climbs), everything is checked before
anything is deleted or overwritten, a file that is not this command's output is not written over unasked, a
checkpoint carries its run's identity, the run lock survives whatever sits at its path, and every entry point
reports a user error as one line.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys

import pytest
from conftest import REPO, one_line_error

from decentral.errors import run_main
from decentral.pretrained import PRETRAINED_DIR


def _pretrained(capsys, *argv):
    from decentral.pretrained.__main__ import main

    code = run_main("python -m decentral.pretrained", main, [str(a) for a in argv])
    captured = capsys.readouterr()
    return type("Result", (), {"returncode": code, "stdout": captured.out, "stderr": captured.err})


# -- names are names ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["..", "", ".", "/tmp/elsewhere", "../default", "a/b", ".hidden", "-x"])
def test_a_pretrained_name_that_is_not_a_plain_folder_name_is_refused_before_anything(capsys, tmp_path, name):
    before = sorted(p.name for p in PRETRAINED_DIR.parent.iterdir())
    shipped = sorted(p.name for p in PRETRAINED_DIR.iterdir())
    result = _pretrained(capsys, tmp_path / "no_run", f"--name={name}")
    assert "pretrained controller name" in one_line_error(result)
    assert sorted(p.name for p in PRETRAINED_DIR.parent.iterdir()) == before
    assert sorted(p.name for p in PRETRAINED_DIR.iterdir()) == shipped


def test_evaluate_pretrained_does_not_climb_out_of_the_package(capsys):
    from conftest import run_cli

    result = run_cli("evaluate", "--pretrained", "../pretrained/default", "--episodes", "1")
    assert "no pretrained controller" in one_line_error(result)


def test_the_pretrained_entry_point_reports_user_errors_in_one_line(capsys, tmp_path):
    assert "--episodes must be" in one_line_error(_pretrained(capsys, tmp_path, "--episodes", "0"))
    assert "not found" in one_line_error(_pretrained(capsys, tmp_path / "missing", "--name", "fresh"))
    # and as a process: `python -m decentral.pretrained` itself
    result = subprocess.run([sys.executable, "-m", "decentral.pretrained", str(tmp_path / "missing"),
                             "--name", "fresh"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert one_line_error(result).startswith("python -m decentral.pretrained: error:")
    assert not (PRETRAINED_DIR / "fresh").exists()


def test_a_pretrained_checkpoint_choice_of_another_kind_is_one_line(capsys, tiny_run):
    assert "--checkpoint" in one_line_error(_pretrained(capsys, tiny_run, "--checkpoint", "nosuch", "--name", "x"))
    assert not (PRETRAINED_DIR / "x").exists()


# -- everything checked before anything is deleted --------------------------------------------------------

def _snapshot(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("override, expected", [
    ("connectome.source=/nonexistent/tables.csv", "/nonexistent"),
    ("env.reference=/nonexistent/gait.npz", "env.reference"),
    ("env.workers=8", "env.workers"),
])
def test_train_force_with_a_config_that_cannot_train_keeps_the_earlier_run(tiny_run, tmp_path, override, expected):
    from conftest import TINY, run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    before = _snapshot(run)
    result = run_cli("train", "--run-dir", run, "--force", *TINY, "--set", "run.iterations=1", "--set", override)
    assert expected in one_line_error(result)
    assert _snapshot(run) == before


# -- a checkpoint has its run's identity ----------------------------------------------------------------------

def test_every_checkpoint_of_a_run_carries_the_runs_id(tiny_run):
    import torch

    from decentral.assembly.run_identity import read_run_id

    run_id = read_run_id(tiny_run)
    assert run_id is not None and len(run_id) == 32
    ids = {torch.load(p, weights_only=False).get("run_id") for p in (tiny_run / "checkpoints").glob("*.pt")}
    assert ids == {run_id}


def _rewrite(path, change):
    import torch

    payload = torch.load(path, weights_only=False)
    change(payload)
    torch.save(payload, path)


def _foreign_id(payload):
    payload["run_id"] = "0" * 32


def _foreign_seed_without_id(payload):  # a run from before run ids: only its config tells it apart
    payload.pop("run_id", None)
    payload["config"]["run"]["seed"] = 12345


@pytest.mark.parametrize("change", [_foreign_id, _foreign_seed_without_id])
@pytest.mark.parametrize("name, choice", [("best.pt", "best"), ("model_2.pt", "2"), ("model_2.pt", None)])
def test_another_runs_checkpoint_copied_in_is_not_evaluated_as_this_runs(tiny_run, tmp_path, change, name, choice):
    from conftest import run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "checkpoints" / "best.pt").unlink() if name != "best.pt" else None
    _rewrite(run / "checkpoints" / name, change)
    args = ["evaluate", run, "--episodes", "1", "--out", tmp_path / "eval"] + (["--checkpoint", choice] if choice else [])
    foreign = ("is not run folder", "belongs to run")
    assert any(text in one_line_error(run_cli(*args)) for text in foreign)
    given = run_cli("evaluate", run, "--checkpoint", run / "checkpoints" / name, "--episodes", "1",
                    "--out", tmp_path / "eval")
    assert any(text in one_line_error(given) for text in foreign)
    assert not (tmp_path / "eval").exists()


def test_resume_refuses_a_foreign_best_pt_before_it_trains(tiny_run, tmp_path):
    from conftest import TINY, run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    _rewrite(run / "checkpoints" / "best.pt", _foreign_id)
    before = _snapshot(run)
    result = run_cli("train", "--run-dir", run, "--resume", *TINY, "--set", "run.iterations=3")
    assert "best.pt belongs to run" in one_line_error(result)
    assert _snapshot(run) == before


def test_a_run_without_an_id_accepts_its_own_checkpoints(tiny_run, tmp_path):
    from conftest import run_cli

    run = tmp_path / "old"
    shutil.copytree(tiny_run, run)
    (run / "run_id").unlink()
    for path in (run / "checkpoints").glob("*.pt"):
        _rewrite(path, lambda payload: payload.pop("run_id"))
    result = run_cli("evaluate", run, "--episodes", "1", "--out", tmp_path / "eval")
    assert result.returncode == 0, result.stderr
    shipped = run_cli("evaluate", "--pretrained", "default", "--episodes", "1", "--out", tmp_path / "shipped")
    assert shipped.returncode == 0, shipped.stderr


@pytest.mark.parametrize("evaluation, expected", [
    (7, "`evaluation` must be a mapping"),
    ({"mean_return": "300"}, "mean_return must be a finite number"),
    ({"mean_return": float("nan")}, "mean_return must be a finite number"),
    ({"mean_return": 1.0, "gait": "limp"}, "gait must be a mapping"),
    ({"mean_return": 1.0, "episodes": -1}, "episodes must be an integer"),
])
def test_a_damaged_best_evaluation_is_one_line_in_evaluate_and_resume(tiny_run, tmp_path, evaluation, expected):
    from conftest import TINY, run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    _rewrite(run / "checkpoints" / "best.pt", lambda payload: payload.update(evaluation=evaluation))
    assert expected in one_line_error(run_cli("evaluate", run, "--episodes", "1", "--out", tmp_path / "eval"))
    before = _snapshot(run)
    assert expected in one_line_error(run_cli("train", "--run-dir", run, "--resume", *TINY,
                                              "--set", "run.iterations=3"))
    assert _snapshot(run) == before


def test_a_partial_best_evaluation_without_gait_is_read_as_not_alternating(tiny_run, tmp_path):
    from conftest import TINY, run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    _rewrite(run / "checkpoints" / "best.pt", lambda payload: payload.update(evaluation={"mean_return": -1e9}))
    result = run_cli("evaluate", run, "--episodes", "1", "--out", tmp_path / "eval")
    assert result.returncode == 0 and "return -1000000000.0 (episodes not recorded" in result.stdout
    resumed = run_cli("train", "--run-dir", run, "--resume", *TINY, "--set", "run.iterations=3",
                      "--set", "run.eval_interval=1", "--set", "run.eval_episodes=1")
    assert resumed.returncode == 0, resumed.stderr
    import torch

    assert torch.load(run / "checkpoints" / "best.pt", weights_only=False)["evaluation"]["mean_return"] > -1e9


def test_a_non_ascii_digit_is_not_an_iteration(tiny_run):
    from conftest import run_cli

    assert "expected best, latest" in one_line_error(run_cli("evaluate", tiny_run, "--checkpoint", "²"))


# -- the run lock survives what can sit at its path -------------------------------------------------------------

def test_a_lock_path_that_is_a_symlink_or_fifo_is_refused_and_its_target_untouched(tmp_path):
    from decentral.errors import UserError
    from decentral.runners import run_lock

    precious = tmp_path / "notes.txt"
    precious.write_text("my notes\n")
    run = tmp_path / "run"
    run.mkdir()
    (run / ".lock").symlink_to(precious)
    with pytest.raises(UserError, match="symbolic link"):
        run_lock.acquire(run)
    with pytest.raises(UserError, match="symbolic link"):
        run_lock.check_free(run)
    assert precious.read_text() == "my notes\n"
    (run / ".lock").unlink()
    os.mkfifo(run / ".lock")
    with pytest.raises(UserError, match="not a regular file"):
        run_lock.acquire(run)
    assert not run_lock.holds(run)


def test_a_holder_that_wrote_no_line_is_named_as_another_process(tmp_path):
    import fcntl

    from decentral.errors import UserError
    from decentral.runners import run_lock

    run = tmp_path / "run"
    run.mkdir()
    with open(run / ".lock", "w") as holder:  # what `flock RUN/.lock CMD` leaves: a lock, an empty file
        fcntl.flock(holder, fcntl.LOCK_EX)
        with pytest.raises(UserError, match="in use by another process"):
            run_lock.acquire(run)
        with pytest.raises(UserError, match="in use by another process"):
            run_lock.check_free(run)


# -- no file written over that is not this command's own output -------------------------------------------------

def test_reference_record_does_not_write_over_a_checkpoint_and_checks_out_before_the_rollout(tiny_run, tmp_path):
    from conftest import run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    checkpoint = run / "checkpoints" / "model_2.pt"
    before = checkpoint.read_bytes()
    result = run_cli("reference", "record", run, "--out", checkpoint, "--steps", "100", "--skip", "0")
    assert "exists and is a file this command did not write" in one_line_error(result)
    assert checkpoint.read_bytes() == before
    (tmp_path / "file").write_text("x")
    for out, expected in [(run / "checkpoints", "is a folder"), (tmp_path / "file" / "g.npz", "is not a folder"),
                          ("/proc/decentral/g.npz", "not writable")]:
        assert expected in one_line_error(run_cli("reference", "record", run, "--out", out))
    assert "--seed must be" in one_line_error(run_cli("reference", "record", run, "--out", tmp_path / "g.npz",
                                                      "--seed", "-1"))
    short = run_cli("reference", "record", run, "--out", tmp_path / "g.npz", "--steps", "10", "--skip", "0")
    assert "--skip must be" in one_line_error(short)


def test_reference_convert_refuses_its_input_as_out_and_writes_readable_files(tmp_path):
    import numpy as np
    from conftest import run_cli

    rng = np.random.default_rng(0)
    t = np.arange(200)[:, None]
    states = np.concatenate([np.sin(2 * np.pi * t / 16) * np.ones((1, 24))] * 1, axis=1)
    states = np.concatenate([states, states[-1:]])
    actions = np.clip(np.sin(2 * np.pi * t / 16) * np.ones((1, 4)) + 0.01 * rng.normal(size=(200, 4)), -1, 1)
    np.save(tmp_path / "s.npy", states)
    np.save(tmp_path / "a.npy", actions)
    before = (tmp_path / "s.npy").read_bytes()
    same = run_cli("reference", "convert", "--states", tmp_path / "s.npy", "--actions", tmp_path / "a.npy",
                   "--out", tmp_path / "s.npy")
    assert "is also an input" in one_line_error(same)
    assert (tmp_path / "s.npy").read_bytes() == before
    out = tmp_path / "gait.npz"
    args = ("reference", "convert", "--states", tmp_path / "s.npy", "--actions", tmp_path / "a.npy", "--out", out)
    assert run_cli(*args).returncode == 0
    assert run_cli(*args).returncode == 0  # its own output is replaced
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask


def test_ablate_keep_runs_replaces_only_its_own_stripped_copy_and_checks_before_the_sweep(tmp_path):
    import fcntl

    from ablation_tiny import write_ablation
    from conftest import run_cli

    spec = write_ablation(tmp_path / "spec", iterations=2, seeds=1, jobs=1,
                          variants="  full: {run.eval_episodes: 1}\n")
    out, kept = tmp_path / "ablation", tmp_path / "kept"
    first = run_cli("ablate", "--config", spec, "--out", out, "--keep-runs", kept)
    assert first.returncode == 0, first.stderr
    again = run_cli("ablate", "--config", spec, "--out", out, "--keep-runs", kept)  # its own copy: replaced
    assert again.returncode == 0 and "kept 1 runs" in again.stdout, again.stderr
    # a complete run folder at DIR/VARIANT/seed_S is not made a stripped copy
    whole = tmp_path / "whole"
    shutil.copytree(out / "full" / "seed_0", whole / "full" / "seed_0")
    before = _snapshot(whole)
    result = run_cli("ablate", "--config", spec, "--out", out, "--keep-runs", whole)
    assert "holds a run of its own" in one_line_error(result)
    assert _snapshot(whole) == before
    # a run being trained there (its lock held) is not replaced either
    with open(kept / "full" / "seed_0" / ".lock", "w") as holder:  # as another process's `decentral train`
        fcntl.flock(holder, fcntl.LOCK_EX)
        assert "in use" in one_line_error(run_cli("ablate", "--config", spec, "--out", out, "--keep-runs", kept))
    # another config's kept copy is not replaced
    other = tmp_path / "other"
    shutil.copytree(kept, other)
    config = other / "full" / "seed_0" / "config.yaml"
    config.write_text(config.read_text().replace("seed: 0", "seed: 7", 1))
    assert "another run" in one_line_error(run_cli("ablate", "--config", spec, "--out", out, "--keep-runs", other))
    # files where folders belong
    (tmp_path / "afile").write_text("x")
    assert "not a folder" in one_line_error(run_cli("ablate", "--config", spec, "--out", out,
                                                    "--keep-runs", tmp_path / "afile"))
    (tmp_path / "seedfile" / "full").mkdir(parents=True)
    (tmp_path / "seedfile" / "full" / "seed_0").write_text("x")
    assert "not a folder" in one_line_error(run_cli("ablate", "--config", spec, "--out", out,
                                                    "--keep-runs", tmp_path / "seedfile"))
    assert (tmp_path / "seedfile" / "full" / "seed_0").read_text() == "x"


# -- robustness: its cache and its arguments ----------------------------------------------------------------

def test_robustness_refuses_a_run_twice_lesion_cases_outside_cases_and_a_per_run_file(tiny_run, tmp_path):
    from conftest import run_cli

    out = tmp_path / "out"
    assert "given twice" in one_line_error(run_cli("robustness", tiny_run, f"again={tiny_run}", "--out", out))
    outside = run_cli("robustness", tiny_run, "--cases", "native", "--lesion-cases", "iid", "--out", out)
    assert "--lesion-cases iid is not one of --cases" in one_line_error(outside)
    assert not out.exists()
    out.mkdir()
    (out / "per_run").write_text("not a folder")
    assert "per_run" in one_line_error(run_cli("robustness", tiny_run, "--cases", "native", "--lesions", "none",
                                               "--episodes", "1", "--out", out))


@pytest.mark.parametrize("text", ["", "a,b\n1,2\n"])
def test_an_empty_or_foreign_robustness_cache_file_is_one_line(tiny_run, tmp_path, text):
    from conftest import run_cli

    out = tmp_path / "out"
    args = ("robustness", tiny_run, "--cases", "native", "--lesions", "none", "--episodes", "1", "--out", out)
    assert run_cli(*args).returncode == 0
    (cached,) = (out / "per_run").glob("*.csv")
    cached.write_text(text)
    assert "robustness cache" in one_line_error(run_cli(*args))
    assert cached.read_text() == text


# -- values checked where the config is read, not where they crash -------------------------------------------

@pytest.mark.parametrize("override, named", [
    ("env.body.length_scale=[1e-9, 1e-9]", "env.body.length_scale"),
    ("env.body.width_scale=[1e-9, 1.0]", "env.body.width_scale"),
    ("reward.stride=1e300", "reward.stride"),
    ("connectome.leg_neuropils={0: LegNpT1_L, 5: LegNpT1_R}", "connectome.leg_neuropils"),
    ("env.workers=9", "env.workers"),
])
def test_values_that_would_crash_later_are_one_line_config_errors(override, named):
    from decentral.config import load_config
    from decentral.errors import UserError

    with pytest.raises(UserError, match=f"`{named}`") as error:
        load_config(REPO / "configs" / "default.yaml", ["env.num_envs=8", override])
    assert "\n" not in str(error.value)


def test_a_benchmark_script_reports_a_bad_argument_in_one_line(capsys):
    from conftest import run_cli

    assert "--num-envs must be" in one_line_error(run_cli("bench", "env_overhead", "--num-envs", "0"))
    script = subprocess.run([sys.executable, str(REPO / "benchmarks" / "env_overhead.py"), "--num-envs", "0"],
                            capture_output=True, text=True, timeout=300)
    assert one_line_error(script).startswith("benchmarks/env_overhead.py: error: --num-envs must be")


def test_connectome_synth_does_not_add_tables_beside_a_tsv_export(tmp_path):
    from conftest import run_cli

    export = tmp_path / "export"
    export.mkdir()
    (export / "neurons.tsv").write_text("bodyId\ttype\n1\tx\n")
    result = run_cli("connectome", "synth", "--out", export)
    assert "already holds tables (neurons.tsv)" in one_line_error(result)
    assert sorted(p.name for p in export.iterdir()) == ["neurons.tsv"]


def test_resume_with_a_folder_at_config_yaml_is_one_line_before_training(tiny_run, tmp_path):
    from conftest import TINY, run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "config.yaml").unlink()
    (run / "config.yaml").mkdir()
    before = _snapshot(run)
    result = run_cli("train", "--run-dir", run, "--resume", *TINY, "--set", "run.iterations=3")
    assert "is a folder" in one_line_error(result)
    assert _snapshot(run) == before


# -- left from the earlier corpus ---------------------------------------------------------------------------

def test_a_render_without_a_display_is_one_line(tmp_path):
    from conftest import run_cli_subprocess

    env = {"SDL_VIDEODRIVER": "x11", "DISPLAY": ""}
    result = run_cli_subprocess("evaluate", "--pretrained", "default", "--episodes", "1", "--render", "--out",
                                tmp_path / "eval", env=env, timeout=300)
    assert "--render cannot open a window" in one_line_error(result)


def test_a_foreign_metrics_csv_in_an_ablation_folder_is_one_line(tmp_path):
    from decentral.ablation.aggregate import RunRef, load_curve
    from decentral.errors import UserError

    (tmp_path / "metrics.csv").write_text("a,b\n1,2\n")
    with pytest.raises(UserError, match="is not a training run's metrics.csv"):
        load_curve(RunRef("full", 0, tmp_path, 2))
    assert (tmp_path / "metrics.csv").read_text() == "a,b\n1,2\n"  # left as it was


# -- issue 49: the new surfaces hardened --------------------------------------------------------------------

@pytest.mark.parametrize("inside", ["checkpoints/model_2.pt", "."])
def test_train_force_refuses_an_init_checkpoint_inside_the_folder_it_replaces(tiny_run, tmp_path, inside):
    from conftest import TINY, run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    before = _snapshot(run)
    init = run / inside if inside != "." else run
    result = run_cli("train", "--run-dir", run, "--force", *TINY, "--set", "run.iterations=1",
                     "--set", f"run.init_checkpoint={init}")
    assert "which --force deletes" in one_line_error(result) and "run.init_checkpoint" in result.stderr
    assert _snapshot(run) == before  # nothing deleted


def test_train_force_clears_a_clones_outputs_and_nothing_else(tmp_path):
    from decentral.commands.train import PREVIOUS_OUTPUTS, remove_previous_outputs

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "model_0.pt").write_bytes(b"x")
    for name in ("cloning.json", "config.yaml", "run_id", "notes.txt", ".lock"):
        (run / name).write_text("x")
    remove_previous_outputs(run)
    assert "cloning.json" in PREVIOUS_OUTPUTS
    assert sorted(p.name for p in run.iterdir()) == [".lock", "notes.txt"]  # the user's own file stays


def test_clone_force_over_a_training_run_deletes_nothing(tiny_run, tmp_path):
    from conftest import run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    before = _snapshot(run)
    result = run_cli("clone", "--out", run, "--force", "--iterations", "1", "--rollout-steps", "5")
    message = one_line_error(result)
    assert "is not an earlier clone" in message and "metrics.csv" in message and "nothing was deleted" in message
    assert _snapshot(run) == before


def test_clone_force_accepts_an_earlier_clone_only(tmp_path):
    from decentral.commands.clone import check_only_clone_outputs
    from decentral.errors import UserError

    clone = tmp_path / "clone"
    (clone / "checkpoints").mkdir(parents=True)
    (clone / "checkpoints" / "model_0.pt").write_bytes(b"x")
    (clone / "eval").mkdir()
    for name in ("cloning.json", "config.yaml", "run_id"):
        (clone / name).write_text("x")
    check_only_clone_outputs(clone, sorted(p.name for p in clone.iterdir()))  # an earlier clone: replaced
    (clone / "cloning.json").unlink()
    with pytest.raises(UserError, match="no cloning.json"):
        check_only_clone_outputs(clone, sorted(p.name for p in clone.iterdir()))
    (clone / "cloning.json").write_text("x")
    (clone / "checkpoints" / "model_5.pt").write_bytes(b"x")
    with pytest.raises(UserError, match="checkpoints/model_5.pt"):
        check_only_clone_outputs(clone, sorted(p.name for p in clone.iterdir()))


@pytest.mark.parametrize("override", ["env.neighbourhood_k=3", "env.leg_phase_offset=0.5", "env.lidar=true",
                                      "env.include_phase_in_obs=true"])
def test_a_key_the_mlp_baseline_ignores_is_refused_and_its_default_accepted(override):
    from decentral.config import load_config
    from decentral.errors import UserError

    key, value = override.split("=")
    with pytest.raises(UserError, match=f"`{key}` in .*mlp_baseline.yaml is .*does not read it") as error:
        load_config(REPO / "configs" / "mlp_baseline.yaml", [override])
    assert "\n" not in str(error.value)
    default = {"env.neighbourhood_k": "1", "env.leg_phase_offset": "0.0", "env.lidar": "false",
               "env.include_phase_in_obs": "false"}[key]
    assert getattr(load_config(REPO / "configs" / "mlp_baseline.yaml", [f"{key}={default}"]).env, key[4:]) \
        == load_config(None).env.__dict__[key[4:]]
    overrides = [override] + (["env.include_phase_in_obs=true"] if key == "env.leg_phase_offset" else [])
    load_config(REPO / "configs" / "default.yaml", overrides)  # a per-joint controller reads it


def test_json_outputs_are_strict_json(tiny_run, tmp_path):
    import json
    import math

    from conftest import run_cli

    from decentral import strict_json

    def strict(text):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))

    assert strict(strict_json.dumps({"a": math.nan, "b": [math.inf, 1.0], "c": (2, -math.inf)})) == \
        {"a": None, "b": [None, 1.0], "c": [2, None]}
    result = run_cli("evaluate", tiny_run, "--episodes", "1", "--json", "--out", tmp_path / "eval")
    assert result.returncode == 0, result.stderr
    printed = strict(result.stdout)
    assert printed["episodes"] == 1 and printed["std_return"] is None
    assert strict((tmp_path / "eval" / "summary.json").read_text()) == printed


@pytest.mark.parametrize("redirect", [">&-", ">/dev/full"])
def test_a_failed_write_to_standard_output_is_one_line_and_not_exit_0(redirect):
    command = f"{shlex.quote(sys.executable)} -m decentral.cli connectome summary --synthetic --json {redirect}"
    result = subprocess.run(["bash", "-c", command], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert "cannot write to standard output" in one_line_error(result)


@pytest.mark.parametrize("value", ["disable", "2", "0.0", "enabled"])
def test_an_environment_switch_outside_its_documented_values_is_one_line(value):
    from conftest import run_cli

    result = run_cli("connectome", "summary", "--synthetic", env={"DECENTRAL_FUSED": value})
    message = one_line_error(result)
    assert f"DECENTRAL_FUSED={value!r}" in message and "0, false, off, no" in message


def test_the_documented_switch_values_are_read_as_documented(monkeypatch):
    from decentral.errors import switch

    for value, expected in (("0", False), ("off", False), (" No ", False), ("1", True), ("TRUE", True), ("", True)):
        monkeypatch.setenv("DECENTRAL_FUSED", value)
        assert switch("DECENTRAL_FUSED") is expected, value
    monkeypatch.delenv("DECENTRAL_FUSED")
    assert switch("DECENTRAL_FUSED") is True


def test_dagger_and_the_ppo_teacher_term_label_the_clean_state_under_observation_noise(monkeypatch):
    import numpy as np

    from decentral.adapters.rsl_vec_env import JointWalkerRslEnv
    from decentral.assembly.parts import assemble, make_vec_env
    from decentral.cloning import dataset
    from decentral.cloning.teacher import HeuristicTeacher
    from decentral.config import load_config

    config = load_config(None, ["env.body.obs_noise=0.2", "env.num_envs=2", "ppo.num_mini_batches=2", "env.max_cycles=30"])
    labelled = []
    original = HeuristicTeacher.label
    monkeypatch.setattr(HeuristicTeacher, "label", lambda self, gym_obs: (labelled.append(np.array(gym_obs)),
                                                                         original(self, gym_obs))[1])

    class Recording:  # the vector env, recording the clean and the noisy state each label is taken in
        def __init__(self, env):
            self.env, self.clean, self.noisy = env, [], []

        def __getattr__(self, name):
            return getattr(self.env, name)

        def reset(self, **kwargs):
            obs, state = self.env.reset(**kwargs)
            self.last_state = state
            return obs, state

        def step(self, actions):
            self.clean.append(np.array(self.env.gym_observation))
            self.noisy.append(np.array(self.last_state[:, :24]))
            out = self.env.step(actions)
            self.last_state = out[1]
            return out

    env = Recording(make_vec_env(config, num_envs=2, seed=5))
    actor = assemble(config).build_actor()
    dataset.collect(actor, env, 1.0, 6, 5, np.random.default_rng(0))
    assert len(labelled) == 6
    np.testing.assert_array_equal(np.stack(labelled), np.stack(env.clean))  # DAgger: the clean state
    assert not np.allclose(np.stack(env.clean), np.stack(env.noisy))  # the noise is there to be ignored
    labelled.clear()
    vec = make_vec_env(config, num_envs=2, seed=5)
    rsl = JointWalkerRslEnv(vec, teacher=True)
    rsl.reset(seed=5)
    import torch

    clean = []
    for _ in range(3):
        rsl.step(torch.zeros(2, 4))
        clean.append(np.array(vec.gym_observation))
    np.testing.assert_array_equal(np.stack(labelled[-3:]), np.stack(clean))  # the PPO term: the same clean state
    vec.close()
    env.env.close()


@pytest.mark.parametrize("override, expected", [
    ("ppo.learning_rate=" + "1" * 400, "`ppo.learning_rate` expects a number of magnitude at most 1.8e308, got an "
                                       "integer of 400 digits"),
    ("reward.native=" + "9" * 400, "`reward.native` expects a number"),
    ("run.iterations=" + "1" * 400, "`run.iterations` expects an integer of magnitude at most 2**63 - 1"),
    ("env.body.hull_mass_scale=[1, " + "1" * 400 + "]", "`env.body.hull_mass_scale[1]` expects a number"),
])
def test_a_huge_number_is_one_line_where_it_is_parsed(override, expected):
    from decentral.config import load_config
    from decentral.errors import UserError

    with pytest.raises(UserError) as error:
        load_config(None, [override])
    assert expected in str(error.value) and "\n" not in str(error.value)


def test_a_yaml_file_above_the_size_limit_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    from decentral.config import load_config, loading
    from decentral.errors import UserError

    big = tmp_path / "big.yaml"
    big.write_text("x: [" + "1, " * (loading.MAX_YAML_BYTES // 3 + 10) + "1]\n")
    monkeypatch.setattr(loading.UniqueKeyLoader, "compose_document",
                        lambda self: pytest.fail("composed a file above the size limit"))
    with pytest.raises(UserError, match=f"config file {big} is larger than the limit of 1,048,576 bytes"):
        load_config(big)


def test_the_value_limit_blames_aliases_only_where_there_are_some(tmp_path, monkeypatch):
    from decentral.config import load_config, loading
    from decentral.errors import UserError

    monkeypatch.setattr(loading, "MAX_YAML_NODES", 1000)
    flat = tmp_path / "flat.yaml"
    flat.write_text("x: [" + ", ".join(["1"] * 2000) + "]\n")
    with pytest.raises(UserError) as error:
        load_config(flat)
    assert "holds more than 1,000 values" in str(error.value) and "alias" not in str(error.value)
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
                    "c: [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\n")
    with pytest.raises(UserError, match="aliases expand to more than 1,000 values"):
        load_config(bomb)


def test_clone_uses_no_more_workers_than_a_batch_has_walkers():
    from decentral.cloning.dagger import _with_workers_for
    from decentral.config import load_config

    config = load_config(None, ["env.workers=2", "env.num_envs=4"])
    assert _with_workers_for(config, 1).env.workers == 1 and config.env.workers == 2  # the config is not changed
    assert _with_workers_for(config, 2) is config


def test_a_run_whose_config_yaml_is_not_a_mapping_is_one_line_in_evaluate(tiny_run, tmp_path):
    from conftest import run_cli

    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    (run / "config.yaml").write_text("- a\n- b\n")
    result = run_cli("evaluate", run, "--episodes", "1", "--out", tmp_path / "eval")
    assert f"{run / 'config.yaml'} must hold a mapping" in one_line_error(result)


def test_a_damaged_cached_kernel_is_rebuilt_not_loaded(tmp_path, monkeypatch):
    from decentral.brain import fused

    compiler = fused._compiler()
    assert compiler is not None, "the fused kernel's tests need a C++ compiler"
    monkeypatch.setenv("DECENTRAL_CACHE_DIR", str(tmp_path))
    built = fused._build(compiler)
    digest = built.with_name(built.name + fused.DIGEST_SUFFIX)
    assert fused._verified(built) and digest.read_text().strip() == fused._file_digest(built)
    good = built.read_bytes()
    built.write_bytes(good[: len(good) // 3])  # truncated: mapping it would end in SIGBUS
    assert not fused._verified(built)
    rebuilt = fused._build(compiler)
    assert rebuilt == built and fused._verified(rebuilt) and len(rebuilt.read_bytes()) == len(good)
    digest.unlink()  # a library without its digest (an older cache) is not trusted either
    assert not fused._verified(built)


def test_ablate_refuses_a_damaged_metrics_row_before_anything_trains(tmp_path):
    from types import SimpleNamespace

    from decentral.ablation.run import check_metrics_rows
    from decentral.errors import UserError

    job = SimpleNamespace(run_dir=tmp_path, name="full seed 0")
    good = "iteration,env_steps,mean_return\n0,64,-3.5\n1,128,\n"
    (tmp_path / "metrics.csv").write_text(good)
    check_metrics_rows(job)
    for damaged, named in ((good + "garbage,line\n", "line 4 is not a metrics row"),
                           (good + "2,xx,1.0\n", "line 4 has 'xx' in column `env_steps`")):
        (tmp_path / "metrics.csv").write_text(damaged)
        with pytest.raises(UserError, match=named) as error:
            check_metrics_rows(job)
        assert "run the ablation again" in str(error.value)


def test_a_schedule_phase_beyond_the_budget_is_a_warning_not_an_error():
    from decentral.commands.train import plural, unreached_phases
    from decentral.config import load_config

    text = unreached_phases(load_config(None, ["run.iterations=3"]))  # the default's phase 1 starts at 20
    assert text.startswith("schedule phase 1 starts at iteration 20, at or after the last of 3 iterations")
    assert unreached_phases(load_config(None, ["run.iterations=30"])) is None
    assert unreached_phases(load_config(REPO / "configs" / "mlp_baseline.yaml")) is None
    assert (plural(1, "iteration"), plural(2, "iteration"), plural(1024, "env step")) == \
        ("1 iteration", "2 iterations", "1,024 env steps")


def test_a_train_that_fails_on_its_input_leaves_no_lock_behind(tmp_path):
    from conftest import TINY, run_cli

    fresh = tmp_path / "new" / "run"
    result = run_cli("train", "--run-dir", fresh, *TINY, "--set", "run.init_checkpoint=/nonexistent/model_0.pt")
    assert "checkpoint file not found" in one_line_error(result)
    assert not (tmp_path / "new").exists()  # neither the lock file nor the folders made for it
    empty = tmp_path / "empty"
    empty.mkdir()
    one_line_error(run_cli("train", "--run-dir", empty, *TINY, "--set", "run.init_checkpoint=/nonexistent.pt"))
    assert list(empty.iterdir()) == []  # the folder as it was


def _commands() -> list[list[str]]:
    """Every `decentral` (sub-)command, as the argv that reaches its parser."""
    import argparse

    from decentral.cli import build_parser

    found = []

    def walk(parser, prefix):
        found.append(prefix)
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, prefix + [name])

    walk(build_parser(), [])
    return found


# Runs each benchmark script as `python benchmarks/NAME.py --no-such-option` would (its `__main__` block, through
# runpy), all in one interpreter: the scripts import torch at the top, and one new interpreter per script made
# this test take two minutes. tests above run one script as a real process (`env_overhead.py`).
_SCRIPTS_DRIVER = """
import contextlib, io, json, runpy, sys, traceback
results = {}
for script in sys.argv[1:]:
    err = io.StringIO()
    sys.argv = [script, "--no-such-option"]
    code = 0
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            runpy.run_path(script, run_name="__main__")
        except SystemExit as done:
            code = done.code
        except BaseException:
            traceback.print_exc()
            code = "exception"
    results[script] = [code, err.getvalue()]
print(json.dumps(results))
"""


def test_every_entry_point_reports_a_bad_argument_in_one_line():
    import json
    from concurrent.futures import ThreadPoolExecutor

    commands = _commands()
    assert ["connectome", "summary"] in commands and ["train"] in commands and [] in commands
    scripts = [str(p) for p in sorted((REPO / "benchmarks").glob("*.py")) if not p.name.startswith("_")]
    assert len(scripts) >= 10

    def bad(argv):
        return argv, subprocess.run([sys.executable, "-m", "decentral.cli", *argv, "--no-such-option"], cwd=REPO,
                                    capture_output=True, text=True, timeout=300)

    def check(entry, code, stderr):
        assert code == 2, (entry, code, stderr[-1500:])
        assert "Traceback" not in stderr and stderr.strip().count("\n") == 0, (entry, stderr)
        # argparse's usage error (the unknown option, or a required argument reported first), as one line
        assert ": error: " in stderr, (entry, stderr)

    with ThreadPoolExecutor(max_workers=4) as pool:
        scripts_run = pool.submit(subprocess.run, [sys.executable, "-c", _SCRIPTS_DRIVER, *scripts], cwd=REPO,
                                  capture_output=True, text=True, timeout=600)
        for argv, result in pool.map(bad, commands):
            check(["decentral", *argv], result.returncode, result.stderr)
        done = scripts_run.result()
    assert done.returncode == 0, done.stderr[-2000:]
    results = json.loads(done.stdout.strip().splitlines()[-1])
    assert sorted(results) == scripts
    for script, (code, stderr) in results.items():
        check(script, code, stderr)
