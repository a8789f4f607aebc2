"""One ablation run folder: what counts as trained, and a folder still being trained is not trained twice."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys

import pytest

from decentral.ablation.run import TRAINING_MARKER, check_not_training, trained_iterations
from decentral.errors import UserError


def test_trained_iterations_is_the_larger_of_done_json_and_the_latest_checkpoint(tmp_path):
    assert trained_iterations(tmp_path) == 0
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "model_40.pt").write_bytes(b"")
    assert trained_iterations(tmp_path) == 40
    (tmp_path / "done.json").write_text(json.dumps({"iterations": 30}))  # finished at 30, then resumed to 40
    assert trained_iterations(tmp_path) == 40
    (tmp_path / "done.json").write_text("{not json")
    assert trained_iterations(tmp_path) == 40


def test_a_folder_still_trained_by_a_live_process_is_an_error(tmp_path):
    marker = tmp_path / TRAINING_MARKER
    check_not_training(tmp_path)  # no marker
    marker.write_text(f"{socket.gethostname()} {os.getpid()}\n")  # this test process: alive
    with pytest.raises(UserError, match=f"still being trained by process {os.getpid()}"):
        check_not_training(tmp_path)
    ended = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    marker.write_text(f"{socket.gethostname()} {int(ended.stdout)}\n")  # that process has ended
    check_not_training(tmp_path)
    marker.write_text(f"another-host {os.getpid()}\n")  # cannot be checked from here
    check_not_training(tmp_path)
