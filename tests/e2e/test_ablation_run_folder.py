"""One ablation run folder: what counts as trained, and a folder still being trained is not trained twice."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from decentral.ablation.run import check_not_training, trained_iterations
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


def test_a_folder_locked_by_a_live_process_is_an_error(tmp_path):
    check_not_training(tmp_path)  # no lock file
    holder = subprocess.Popen([sys.executable, "-c", "import sys; from decentral.runners import run_lock; "
                               f"run_lock.acquire({str(tmp_path)!r}); print('locked', flush=True); sys.stdin.read()"],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": os.getcwd()})
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(UserError, match=f"in use by process {holder.pid}"):
            check_not_training(tmp_path)
    finally:
        holder.communicate("")
    check_not_training(tmp_path)  # the holder has ended: its lock died with it


def test_a_folder_differing_only_in_run_name_is_reused_and_in_a_learned_key_refused(tmp_path):
    import dataclasses

    from decentral.ablation.run import RunJob, check_same_config
    from decentral.config import Config, save_config

    wanted = Config()
    job = RunJob("full", 0, tmp_path, wanted)
    stored = Config()
    stored.run = dataclasses.replace(stored.run, name="renamed", progress=False)
    save_config(stored, tmp_path / "config.yaml")
    check_same_config(job)  # run.name only names the default folder; run.progress is changeable on resume
    stored.ppo = dataclasses.replace(stored.ppo, learning_rate=1e-3)
    save_config(stored, tmp_path / "config.yaml")
    with pytest.raises(UserError, match="`ppo.learning_rate`"):
        check_same_config(job)
