"""An ablation's run processes import the code that scheduled them, whatever their working directory holds."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import decentral
from decentral.ablation.run import same_code_environment, same_code_python

PRINT_ORIGIN = "import decentral, envs; print(decentral.__file__); print(envs.__file__)"


def _shadow_checkout(folder: Path) -> Path:
    """A folder like a checkout of another version: its own `decentral` and `envs` packages."""
    for package in ("decentral", "envs"):
        (folder / package).mkdir()
        (folder / package / "__init__.py").write_text("")
    (folder / "decentral" / "cli.py").write_text("print('the shadow checkout ran')\n")
    return folder


def test_a_plain_python_m_from_another_checkout_imports_that_checkout(tmp_path):
    # The failure the helpers exist for: without them the run trains on the working directory's code.
    shadow = _shadow_checkout(tmp_path)
    result = subprocess.run([sys.executable, "-m", "decentral.cli"], cwd=shadow, capture_output=True, text=True,
                            timeout=120)
    assert "the shadow checkout ran" in result.stdout


def test_a_run_process_imports_this_process_code_not_the_working_directory(tmp_path):
    shadow = _shadow_checkout(tmp_path)
    environment = same_code_environment(dict(os.environ))
    result = subprocess.run([*same_code_python(), "-c", PRINT_ORIGIN], cwd=shadow, env=environment,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    decentral_file, envs_file = result.stdout.split()
    assert Path(decentral_file).resolve() == Path(decentral.__file__).resolve()
    assert not Path(envs_file).resolve().is_relative_to(shadow.resolve())
    cli = subprocess.run([*same_code_python(), "-m", "decentral.cli", "--help"], cwd=shadow, env=environment,
                         capture_output=True, text=True, timeout=120)
    assert cli.returncode == 0 and "the shadow checkout ran" not in cli.stdout and "usage: decentral" in cli.stdout


def test_the_environment_keeps_the_callers_pythonpath_after_the_code_root():
    environment = same_code_environment({"PYTHONPATH": os.pathsep.join(["/elsewhere/a", "/elsewhere/b"]),
                                         "OTHER": "kept"})
    paths = environment["PYTHONPATH"].split(os.pathsep)
    assert paths[-2:] == ["/elsewhere/a", "/elsewhere/b"] and environment["OTHER"] == "kept"
    assert Path(paths[0]) == Path(decentral.__file__).resolve().parents[1]
