"""Issue 37: nothing lost, nothing mistaken for something else.

One test (or a few) per class of case: names are names (never a path that climbs), everything is checked before
anything is deleted or overwritten, a file that is not this command's output is not written over unasked, a
checkpoint carries its run's identity, the run lock survives whatever sits at its path, and every entry point
reports a user error as one line.
"""

from __future__ import annotations

import os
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
