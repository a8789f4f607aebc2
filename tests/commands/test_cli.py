"""The CLI: `decentral --help` and each sub-command's `--help` exit 0 in a subprocess; errors are one line."""

from __future__ import annotations

import subprocess
import sys

import pytest

from decentral.cli import COMMAND_MODULES


def run_cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "decentral.cli", *args], capture_output=True, text=True,
                          timeout=120, **kwargs)


def test_top_level_help_lists_every_command():
    result = run_cli("--help")
    assert result.returncode == 0, result.stderr
    for name in COMMAND_MODULES:
        assert name in result.stdout


@pytest.mark.parametrize("command", COMMAND_MODULES)
def test_subcommand_help(command):
    result = run_cli(command, "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: decentral " + command in result.stdout


def test_config_error_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("ppo:\n  lerning_rate: 0.1\n")
    result = run_cli("train", "--config", str(bad), "--run-dir", str(tmp_path / "run"))
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0, result.stderr
    assert "did you mean `ppo.learning_rate`?" in result.stderr
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "run").exists()


def test_bench_finds_every_benchmark_script_itself(tmp_path):
    from decentral.commands.bench import benchmarks_dir, discover

    scripts = sorted(p.stem for p in benchmarks_dir().glob("*.py"))
    assert sorted(discover()) == scripts and "learning" in scripts
    (tmp_path / "new_bench.py").write_text('"""A new benchmark: what it measures."""\n')
    (tmp_path / "_helper.py").write_text("")
    assert discover(tmp_path) == {"new_bench": "A new benchmark: what it measures"}


def test_building_the_parser_imports_no_torch():
    """Every `decentral` process builds the whole parser first: a sub-command that imports torch (or Ray) while
    registering would make every command, `--help` included, pay for it."""
    import subprocess
    import sys

    code = ("import sys; from decentral.cli import build_parser; build_parser(); "
            "heavy = [m for m in ('torch', 'ray', 'tensordict', 'rsl_rl') if m in sys.modules]; "
            "assert not heavy, heavy")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
