"""Which run a checkpoint belongs to: a checkpoint copied in from another run is refused, not reported as this one's.

A fresh `train` writes a random run id into `<run folder>/run_id` and into every checkpoint it saves (`run_id`).
A checkpoint is this run's when

- its run id, if it has one, is the folder's (a folder without `run_id` accepts no checkpoint with one), and
- its stored config is the folder's `config.yaml` in every key a resume may not change
  (`CHANGEABLE_ON_RESUME`): another seed, wiring or controller is another run.

The second check is what covers runs from before run ids existed (and the shipped controllers): a checkpoint
without an id is accepted where its config agrees. The id is `uuid4` (os.urandom), which touches none of the RNGs
training draws from, so metrics stay bit-identical.
"""

from __future__ import annotations

import math
import re
import uuid
from pathlib import Path

from decentral.config import read_yaml
from decentral.errors import UserError

#: Config keys a resume may change: the budget, how progress is shown and saved, and how many processes step
#: the environments (same results for any count: tests/envs/test_env_vector.py), nothing that changes what is learned.
#: A checkpoint whose config differs from its run folder's in any other key is another run's.
CHANGEABLE_ON_RESUME = ("run.iterations", "run.progress", "run.save_interval", "run.torch_threads", "run.export",
                        "env.workers", "run.eval_interval", "run.eval_episodes")

RUN_ID_NAME = "run_id"
RUN_ID_RE = re.compile(r"[0-9a-f]{32}")


def new_run_id() -> str:
    return uuid.uuid4().hex


def run_id_path(run_dir: str | Path) -> Path:
    return Path(run_dir) / RUN_ID_NAME


def read_run_id(run_dir: str | Path) -> str | None:
    """The folder's run id, None for a folder without one (older runs, shipped controllers)."""
    path = run_id_path(run_dir)
    if not path.exists() and not path.is_symlink():
        return None
    try:
        text = path.read_text().strip() if path.is_file() else None
    except (OSError, UnicodeDecodeError):
        text = None
    if text is None or not RUN_ID_RE.fullmatch(text):
        raise UserError(f"{path} is not a run id (expected 32 hex digits, as `decentral train` writes it); restore "
                        f"it, or remove it if this folder's checkpoints carry no run id")
    return text


def write_run_id(run_dir: str | Path, run_id: str) -> None:
    from decentral.io import atomic_write_text

    atomic_write_text(run_id_path(run_dir), run_id + "\n")


def flat_config(config: dict) -> dict[str, object]:
    """`section.key` -> value of a config as a mapping (a config.yaml, a checkpoint's stored config, or
    `dataclasses.asdict` of a `Config`); lists and mappings stay whole. The one flattening of a config: the identity
    check here and `decentral.runners.resume` (what a resume may change) compare the same way."""
    return {f"{section}.{key}": value for section, fields in config.items() if isinstance(fields, dict)
            for key, value in fields.items()}


def plain_value(value):
    """Tuples and lists alike (YAML has no tuples), NaN equal to NaN: a value as it compares across configs."""
    if isinstance(value, (list, tuple)):
        return [plain_value(v) for v in value]
    if isinstance(value, dict):
        return {k: plain_value(v) for k, v in value.items()}
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return value


def changed_keys(old: dict, new: dict) -> list[str]:
    """The `section.key`s of `old` (config mappings, `flat_config`) whose values differ in `new`, in `old`'s order;
    a key `new` lacks counts as changed."""
    before, after = flat_config(old), flat_config(new)
    missing = object()
    return [key for key in before
            if after.get(key, missing) is missing or plain_value(before[key]) != plain_value(after[key])]


def check_checkpoint_identity(run_dir: str | Path, path: str | Path, payload: dict) -> None:
    """Raise a one-line `UserError` unless the checkpoint `payload` (read from `path`) is `run_dir`'s."""
    run_dir = Path(run_dir)
    hint = "pass the run folder the checkpoint belongs to (or remove the copied-in file)"
    folder_id, checkpoint_id = read_run_id(run_dir), payload.get("run_id")
    if checkpoint_id is not None:
        if not isinstance(checkpoint_id, str) or not RUN_ID_RE.fullmatch(checkpoint_id):
            raise UserError(f"checkpoint {path}: `run_id` must be 32 hex digits, got {str(checkpoint_id)[:60]!r}")
        if checkpoint_id != folder_id:
            where = f"run id {folder_id}" if folder_id else "no run id"
            raise UserError(f"checkpoint {path} belongs to run {checkpoint_id}, not to run folder {run_dir} ({where} "
                            f"in {RUN_ID_NAME}); {hint}")
    config_file = run_dir / "config.yaml"
    if not config_file.is_file():
        return  # a folder without its config.yaml (deleted by hand): the id is all there is to compare
    own, stored = flat_config(read_yaml(config_file)), flat_config(payload.get("config") or {})
    for key in own:
        if key in stored and key not in CHANGEABLE_ON_RESUME and plain_value(own[key]) != plain_value(stored[key]):
            raise UserError(f"checkpoint {path} is not run folder {run_dir}'s: it was trained with `{key}` = "
                            f"{str(stored[key])[:80]}, the run's config.yaml has {str(own[key])[:80]}; {hint}")
