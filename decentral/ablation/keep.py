"""`ablate --keep-runs DIR`: where each finished run's stripped copy goes, and whether what is there may be replaced.

`DIR/VARIANT/seed_S` is replaced only by a copy of the same run: it must be missing, or an earlier stripped copy
(no TensorBoard log, no checkpoint a training could resume from) trained with the same config, and no process may
be writing into it. A complete run folder, a run being trained there, another config's kept copy or a file at
that path is a one-line error, checked before the sweep starts (and again just before the copy is written).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from decentral.ablation.run import RunJob, check_same_config
from decentral.errors import UserError
from decentral.io import check_writable_folder
from decentral.runners import run_lock

HINT = "pass another --keep-runs folder (or remove that folder yourself)"


def keep_target(keep_dir: Path, job: RunJob) -> Path:
    return Path(keep_dir) / job.variant / job.run_dir.name


def _holds_a_whole_run(folder: Path) -> bool:
    """A run folder of its own rather than a stripped copy: it has a TensorBoard log or a resumable checkpoint."""
    import torch

    if (folder / "tensorboard").exists() or (folder / "exported").exists():
        return True
    for checkpoint in (folder / "checkpoints").glob("*.pt"):
        try:
            payload = torch.load(checkpoint, map_location="cpu", weights_only=False)
        except Exception:  # unreadable: not a copy this command wrote
            return True
        algorithm = payload.get("algorithm") if isinstance(payload, dict) else None
        if not isinstance(algorithm, dict) or "critic_state_dict" in algorithm:
            return True
    return False


def check_keep_target(keep_dir: Path, job: RunJob) -> None:
    target = keep_target(keep_dir, job)
    if target.resolve() == job.run_dir.resolve():
        return  # the ablation re-aggregated from its own kept folders: nothing is copied
    if not target.exists() and not target.is_symlink():
        check_writable_folder(target, "--keep-runs folder", HINT)
        return
    if target.is_symlink() or not target.is_dir():
        raise UserError(f"--keep-runs target {target} exists and is not a folder; {HINT}")
    run_lock.check_free(target, f"a process writes into it, so it is not replaced; {HINT}")
    if _holds_a_whole_run(target):
        raise UserError(f"--keep-runs target {target} holds a run of its own (a TensorBoard log or a resumable "
                        f"checkpoint), not a stripped copy, so it is not replaced; {HINT}")
    try:
        check_same_config(dataclasses.replace(job, run_dir=target))
    except UserError as error:
        raise UserError(f"--keep-runs target {target} holds a kept copy of another run, so it is not replaced "
                        f"({error}); {HINT}") from None


def check_keep_targets(keep_dir: Path, jobs: list[RunJob]) -> None:
    """Every `DIR/VARIANT/seed_S` of the sweep may take its run's stripped copy; one-line error otherwise."""
    check_writable_folder(keep_dir, "--keep-runs folder", HINT)
    for job in jobs:
        check_keep_target(keep_dir, job)
