"""`python -m decentral.pretrained RUN_DIR` (issue 49): the getting-started form, without `--name`, does not replace
the controller the package ships; `--force` does, and `--help` says what `--name` does. The package folder is
monkeypatched to a temporary copy, so the shipped one is never touched."""

from __future__ import annotations

import shutil

import pytest
from conftest import one_line_error

import decentral.pretrained as pretrained
from decentral.errors import run_main

SHIPPED = pretrained.PRETRAINED_DIR


def _snapshot(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _ship(capsys, *argv):
    from decentral.pretrained.__main__ import main

    code = run_main("python -m decentral.pretrained", main, [str(a) for a in argv])
    captured = capsys.readouterr()
    return type("Result", (), {"returncode": code, "stdout": captured.out, "stderr": captured.err})


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A temporary copy of the shipped controllers, standing in for the package folder."""
    copy = tmp_path / "pretrained"
    shutil.copytree(SHIPPED / "default", copy / "default")
    monkeypatch.setattr(pretrained, "PRETRAINED_DIR", copy)
    return copy


def test_help_says_what_name_does(capsys):
    from decentral.pretrained.__main__ import main

    with pytest.raises(SystemExit):
        main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "decentral/pretrained/NAME" in text and "--force" in text and "evaluate --pretrained NAME" in text


def test_an_already_shipped_name_is_refused_before_the_run_is_read(capsys, package, tmp_path):
    before = _snapshot(package)
    shipped_before = _snapshot(SHIPPED / "default")
    # No run folder at all: the refusal comes first, before anything is loaded or evaluated.
    for argv in ([tmp_path / "no_run", "--episodes", "1"], [tmp_path / "no_run", "--name", "default"]):
        error = one_line_error(_ship(capsys, *argv))
        assert "'default' is already shipped" in error and "--force" in error and "--name" in error
    assert _snapshot(package) == before
    assert _snapshot(SHIPPED / "default") == shipped_before


def test_a_new_name_ships_and_force_replaces(capsys, package, tiny_run):
    shipped_before = _snapshot(SHIPPED / "default")
    result = _ship(capsys, tiny_run, "--episodes", "1", "--name", "mine")
    assert result.returncode == 0, result.stderr
    assert (package / "mine" / "checkpoints").is_dir()
    assert "decentral evaluate --pretrained mine" in (package / "mine" / "PROVENANCE.md").read_text()
    # Shipping `mine` again needs --force; with it, the folder is replaced (its provenance names the new checkpoint).
    assert "'mine' is already shipped" in one_line_error(_ship(capsys, tiny_run, "--episodes", "1", "--name", "mine"))
    result = _ship(capsys, tiny_run, "--episodes", "1", "--name", "mine", "--checkpoint", "1", "--force")
    assert result.returncode == 0, result.stderr
    assert "checkpoint `model_1.pt`" in (package / "mine" / "PROVENANCE.md").read_text()
    assert sorted(p.name for p in (package / "mine" / "checkpoints").iterdir()) == ["model_1.pt"]
    assert _snapshot(SHIPPED / "default") == shipped_before  # the real package folder is untouched
