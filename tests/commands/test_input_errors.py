"""Bad input that used to end in a traceback (or train silently) is now exit 2 and one line naming it.

The CLI runs in-process (`conftest.run_cli`: the same `main` a user's command runs, without a new interpreter
per case); the bad files are made here, in tmp_path.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY, one_line_error
from conftest import run_cli as cli

from decentral.config import load_config
from decentral.errors import UserError


def train_error(tmp_path: Path, *args: str, env: dict | None = None) -> str:
    run_dir = tmp_path / "run"
    message = one_line_error(cli("train", "--run-dir", str(run_dir), *TINY, *args, env=env))
    assert not (run_dir / "checkpoints").exists()  # refused before training
    return message


@pytest.mark.parametrize("override, expected", [
    ("ppo.learning_rate=-1", "`ppo.learning_rate` in configs/default.yaml must be a finite number > 0, got -1.0"),
    ("ppo.learning_rate=.nan", "`ppo.learning_rate` in configs/default.yaml must be a finite number > 0, got nan"),
    ("env.max_cycles=0", "`env.max_cycles` in configs/default.yaml must be >= 1, got 0"),
    ("brain.critic_hidden_dims=[]", "`brain.critic_hidden_dims` in configs/default.yaml must be a non-empty list"),
    ("brain.mlp_hidden_dims=[64, -4]", "`brain.mlp_hidden_dims` in configs/default.yaml must be a non-empty list of "
                                       "layer sizes >= 1, got [64, -4]"),
    ("brain.activation=elu", "`brain.activation` expects 'tanh' | 'sigmoid' | 'relu' | 'identity', got 'elu'"),
    ("run.iterations=0", "`run.iterations` in configs/default.yaml must be >= 1, got 0"),
    ("ppo.gamma=1.5", "`ppo.gamma` in configs/default.yaml must be in (0, 1], got 1.5"),
])
def test_config_value_out_of_range(tmp_path, override, expected):
    # The command reads configs/default.yaml, and the error names it (the --set is applied to it).
    assert expected in train_error(tmp_path, "--config", "configs/default.yaml", "--set", override)


@pytest.mark.parametrize("override, expected", [
    ("ppo.gamma=0", "in (0, 1], got 0.0"), ("ppo.lam=1.01", "in [0, 1], got 1.01"),
    ("ppo.clip_param=0", "> 0, got 0.0"), ("ppo.max_grad_norm=.inf", "> 0, got inf"),
    ("ppo.init_noise_std=-0.1", "> 0, got -0.1"), ("ppo.num_learning_epochs=0", ">= 1, got 0"),
    ("ppo.entropy_coef=-0.01", ">= 0, got -0.01"), ("env.num_envs=0", ">= 1, got 0"),
    ("env.neighbourhood_k=-1", ">= 0, got -1"), ("run.seed=-1", "in [0, 2**32 - 1], got -1"),
    ("brain.seed=4294967296", "in [0, 2**32 - 1], got 4294967296"), ("reward.native=.nan", "finite number, got nan"),
    ("schedule.phases=[{start_iteration: 0, weights: {knee: {goal: .inf}}}]", "finite number, got inf"),
    ("brain.hidden_init=uniform", "expects 'normal' | 'zeros', got 'uniform'"),
    ("brain.coloring=greedy", "'largest_first' | 'smallest_last'"),
])
def test_more_ranges_checked_at_load(override, expected):
    with pytest.raises(UserError) as info:
        load_config(Path(__file__).resolve().parents[2] / "configs" / "default.yaml", [override])
    assert expected in str(info.value) and override.split("=")[0].split("[")[0] in str(info.value)


def test_allowed_names_come_from_the_components_registries():
    from decentral.brain.core import ACTIVATIONS
    from decentral.brain.init import INIT_SCHEMES

    for activation in ACTIVATIONS:
        assert load_config(None, [f"brain.activation={activation}"]).brain.activation == activation
    for scheme in INIT_SCHEMES:
        assert load_config(None, [f"brain.init={scheme}"]).brain.init == scheme


def test_duplicate_key_names_the_key_file_and_lines(tmp_path):
    config = tmp_path / "dup.yaml"
    config.write_text("ppo:\n  gamma: 0.9\n  lam: 0.9\n  gamma: 0.5\n")
    message = train_error(tmp_path, "--config", str(config))
    assert f"{config} is not valid YAML at line 4: duplicate key `gamma` (first given at line 2)" in message


def test_non_utf8_config(tmp_path):
    config = tmp_path / "latin1.yaml"
    config.write_bytes("run:\n  name: caf\u00e9\n".encode("latin-1"))
    message = train_error(tmp_path, "--config", str(config))
    assert f"config file {config} is not UTF-8 text (byte 0xe9 at offset 16)" in message


@pytest.mark.parametrize("kind", ["npy", "garbage"])
def test_reference_gait_that_is_not_a_gait_file(tmp_path, kind):
    if kind == "npy":
        path = tmp_path / "states.npy"
        np.save(path, np.zeros((10, 24)))
        expected = "is a single .npy array, not a gait file"
    else:
        path = tmp_path / "gait.npz"
        path.write_bytes(b"this is not a zip archive")
        expected = "is not a .npz archive"
    message = train_error(tmp_path, "--set", f"env.reference={path}", "--set", "run.iterations=1")
    assert f"reference gait {path} (env.reference) {expected}" in message


def test_run_dir_that_is_a_file(tmp_path):
    path = tmp_path / "afile"
    path.write_text("")
    assert f"run folder {path} is not a folder" in train_error(tmp_path, "--run-dir", str(path))
    assert f"({path} is a file)" in train_error(tmp_path, "--run-dir", str(path / "run"))


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs a non-root POSIX user (root may write)")
def test_run_dir_that_is_not_writable(tmp_path):
    folder = tmp_path / "read_only"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        assert "is not writable" in train_error(tmp_path, "--run-dir", str(folder / "run"))
    finally:
        folder.chmod(0o755)


def test_multi_process_launch_is_refused(tmp_path):
    message = train_error(tmp_path, "--set", "run.iterations=1", env={"WORLD_SIZE": "2"})
    assert "WORLD_SIZE=2: multi-process (multi-GPU) training is not supported" in message


# -- evaluate -------------------------------------------------------------------------------------


def test_evaluate_torchscript_file_as_checkpoint(tiny_run):
    exported = tiny_run / "exported" / "policy.pt"
    message = one_line_error(cli("evaluate", str(tiny_run), "--checkpoint", str(exported), "--episodes", "1"))
    assert f"{exported} is a TorchScript export" in message and "checkpoints/model_N.pt" in message


def test_evaluate_where_eval_cannot_be_written(tiny_run, tmp_path):
    run_dir = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    shutil.rmtree(run_dir / "eval", ignore_errors=True)  # the shared run may have been evaluated already
    (run_dir / "eval").write_text("")  # a file where the folder should be (what root sees as "read-only")
    message = one_line_error(cli("evaluate", str(run_dir), "--episodes", "1"))
    assert f"evaluation folder {run_dir / 'eval'} is not a folder; pass --out DIR" in message
    out = tmp_path / "elsewhere"
    result = cli("evaluate", str(run_dir), "--episodes", "1", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert (out / "summary.json").is_file()


def test_evaluate_skips_an_unreadable_latest_checkpoint_and_says_so(tiny_run, tmp_path):
    run_dir = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    (run_dir / "checkpoints" / "model_2.pt").write_bytes(b"truncated")
    result = cli("evaluate", str(run_dir), "--checkpoint", "latest", "--episodes", "2", "--json")
    assert result.returncode == 0, result.stderr
    assert "model_2.pt could not be read" in result.stderr and "using model_1.pt instead" in result.stderr
    summary = json.loads(result.stdout)
    assert summary["iteration"] == 1 and summary["checkpoint"].endswith("model_1.pt")
    (run_dir / "checkpoints" / "model_1.pt").write_bytes(b"")
    message = one_line_error(cli("evaluate", str(run_dir), "--checkpoint", "latest", "--episodes", "1"))
    assert "model_2.pt could not be read" in message and "nor can the 1 older one(s)" in message


def test_evaluate_reports_the_sample_std_with_its_label(tiny_run, tmp_path):
    result = cli("evaluate", str(tiny_run), "--episodes", "3", "--out", str(tmp_path / "eval"))
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    returns = np.array(summary["returns"])
    assert summary["std_return"] == pytest.approx(returns.std(ddof=1), abs=0.01)
    expected = f"{summary['mean_return']:.1f} ± {summary['std_return']:.1f} (mean ± sample std, n=3)"
    assert expected in result.stdout and "+-" not in result.stdout


# -- connectome tables ------------------------------------------------------------------------------

NEURONS = "bodyId,type,class\n1,IN03A001,intrinsic neuron\n2,Ti flexor MN,motor neuron\n3,IN13A002,intrinsic neuron\n"
EDGES_HEADER = "bodyId_pre,bodyId_post,weight\n"


def table_error(tmp_path: Path, capsys, edges: str, neurons: str = NEURONS, *args: str) -> str:
    from decentral.cli import main

    (tmp_path / "neurons.csv").write_text(neurons)
    (tmp_path / "connections.csv").write_text(EDGES_HEADER + edges)
    rc = main(["connectome", "summary", "--source", str(tmp_path), *args])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0, err
    return err


def test_synapse_count_above_int64_is_an_error_not_a_wrapped_count(tmp_path, capsys):
    message = table_error(tmp_path, capsys, "1,2,10\n3,2,9223372036854775808\n")
    assert "connections.csv: column 'weight', line 3: synapse count 9223372036854775808 is outside the 64-bit" in message


@pytest.mark.parametrize("table", ["neurons", "connections"])
def test_body_id_above_int64_is_an_error(tmp_path, capsys, table):
    big = "18446744073709551615"
    if table == "neurons":
        message = table_error(tmp_path, capsys, "1,2,10\n", neurons=NEURONS + f"{big},x,intrinsic neuron\n")
        assert f"neurons.csv: column 'bodyId', line 5: bodyId {big} is outside the 64-bit integer range" in message
    else:
        message = table_error(tmp_path, capsys, f"1,2,10\n{big},2,7\n")
        assert f"connections.csv: column 'bodyId_pre', line 3: bodyId {big} is outside" in message


def test_messages_show_plain_values_not_numpy_reprs(tmp_path, capsys):
    message = table_error(tmp_path, capsys, "1,2,10\n3,2,-12\n")
    assert "line 3: -12 is negative" in message and "np." not in message
    message = table_error(tmp_path, capsys, "1,2,10\n3,2,\n")
    assert "line 3: the value is empty" in message and "np." not in message


def test_empty_edge_table_and_all_edges_below_min_weight(tmp_path, capsys):
    assert "connections.csv: the edge table has no rows" in table_error(tmp_path, capsys, "")
    message = table_error(tmp_path, capsys, "1,2,10\n3,2,7\n", NEURONS, "--min-weight", "100")
    assert "connections.csv: all 2 edges are below min_weight 100 synapses (the strongest has 10)" in message
