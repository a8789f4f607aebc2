"""What `decentral train --resume` continues with: the run's own config, its latest checkpoint, the new budget.

A resumed run keeps the hyperparameters it was trained with: the base config is the run folder's
`config.yaml` (or the config stored in the checkpoint when that file is missing), never `--config`'s
default. `--set` may change only the keys in `CHANGEABLE_ON_RESUME`, which decide how long to train and
how the run is logged and saved, not what is learned; any other difference is a one-line error naming the
key, as is a budget below the iterations already trained. Nothing in the run folder is written here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from decentral.assembly.run_identity import CHANGEABLE_ON_RESUME, flat_config
from decentral.assembly.run_identity import changed_keys as changed_config_keys
from decentral.config import Config, config_from_dict, config_with_overrides, load_config, read_yaml
from decentral.errors import UserError



@dataclass(frozen=True)
class ResumePoint:
    """The config to continue with and the checkpoint to continue from."""

    config: Config
    checkpoint: Path
    iteration: int


def flat_items(config: Config) -> dict[str, Any]:
    """`section.key` -> value for every config key (lists and mappings compared whole): `flat_config`."""
    return flat_config(dataclasses.asdict(config))


def changed_keys(old: Config, new: Config) -> list[str]:
    """Keys whose values differ, in config order (`decentral.assembly.run_identity.changed_keys`)."""
    return changed_config_keys(dataclasses.asdict(old), dataclasses.asdict(new))


def _plain(value: Any) -> str:
    return repr(value) if isinstance(value, str) else str(value)


def _refuse_changes(run_config: Config, asked: Config, overrides: list[str], config_file: str | Path | None) -> None:
    fixed = [key for key in changed_keys(run_config, asked) if key not in CHANGEABLE_ON_RESUME]
    if not fixed:
        return
    key = fixed[0]
    overridden = {text.split("=", 1)[0].strip() for text in overrides}
    by_set = any(key == name or key.startswith(name + ".") or name.startswith(key + ".") for name in overridden)
    what = "--set" if by_set or config_file is None else f"--config {config_file}"
    more = f" (and {len(fixed) - 1} more: {', '.join(fixed[1:])})" if len(fixed) > 1 else ""
    raise UserError(
        f"--resume keeps the run's config: {what} changes `{key}` from {_plain(flat_items(run_config)[key])} "
        f"to {_plain(flat_items(asked)[key])}{more}; only {', '.join(CHANGEABLE_ON_RESUME)} may change "
        f"(start a new run with --run-dir to train with other settings)")


def own_config(run_dir: Path, stored: dict, checkpoint: Path) -> tuple[dict, str, Config]:
    """The run's own config as (data, source, Config): its config.yaml, checked against the checkpoint's.

    Without a config.yaml (deleted by hand), the config stored in the checkpoint is the run's config.
    """
    stored_source = f"{checkpoint} (stored config)"
    stored_config = config_from_dict(stored, source=stored_source)
    path = Path(run_dir) / "config.yaml"
    if not path.is_file():
        return stored, stored_source, stored_config
    config = load_config(path)
    fixed = [key for key in changed_keys(stored_config, config) if key not in CHANGEABLE_ON_RESUME]
    if fixed:
        key = fixed[0]
        raise UserError(f"{path} does not match the config {checkpoint.name} was trained with: `{key}` is "
                        f"{_plain(flat_items(config)[key])} there, {_plain(flat_items(stored_config)[key])} in the "
                        f"checkpoint; restore the file (or start a new run with --run-dir)")
    return read_yaml(path), str(path), config


def _check_same_controller(run_dir: Path, checkpoint: Path, kind: str, oldest: Path) -> None:
    """The newest checkpoint must be of the run's controller: the one its config.yaml names, and the one its
    first checkpoint holds (a folder another controller's run was trained into mixes the two runs)."""
    from decentral.assembly.checkpoint import load_checkpoint

    path = Path(run_dir) / "config.yaml"
    if path.is_file():
        run_kind, where = load_config(path).brain.controller, f"its {path.name}"
    elif oldest != checkpoint:
        run_kind, where = load_checkpoint(oldest)["controller_kind"], f"its first checkpoint {oldest.name}"
    else:
        return
    if kind != run_kind:
        raise UserError(f"--resume: the newest checkpoint {checkpoint} holds a `{kind}` controller, but run folder "
                        f"{run_dir} is a `{run_kind}` run ({where}); two runs were written into one folder, so it "
                        f"cannot be resumed: start a new run with --run-dir (or remove the checkpoints that are "
                        f"not this run's)")


def resume_point(run_dir: Path, config_file: str | Path | None, overrides: list[str]) -> ResumePoint:
    """Validate a resume before anything is written: checkpoint readable, config unchanged, budget not shorter.

    `config_file` is `--config` when given explicitly: allowed if it (with the `--set` overrides) differs from
    the run's config only in `CHANGEABLE_ON_RESUME` keys, whose values then apply; so repeating the original
    command line with a larger `run.iterations` resumes.
    """
    from decentral.assembly.checkpoint import best_evaluation, checkpoints_newest_first, load_checkpoint  # torch
    from decentral.assembly.run_identity import check_checkpoint_identity
    from decentral.runners.metrics import check_metrics_file

    run_dir = Path(run_dir)
    found = checkpoints_newest_first(run_dir) if run_dir.is_dir() else []
    if not found:
        raise UserError(f"--resume: no checkpoint in {run_dir / 'checkpoints'}")
    checkpoint = found[0]
    payload = load_checkpoint(checkpoint, training=True)
    _check_same_controller(run_dir, checkpoint, payload["controller_kind"], found[-1])
    iteration = payload["iteration"]
    data, source, run_config = own_config(run_dir, payload["config"], checkpoint)
    check_checkpoint_identity(run_dir, checkpoint, payload)
    best_evaluation(run_dir)  # a best.pt of another run, or with damaged figures, fails here, not mid-training
    check_metrics_file(run_dir / "metrics.csv")
    if config_file is not None and Path(config_file).resolve() != (run_dir / "config.yaml").resolve():
        data, source = read_yaml(config_file), str(config_file)
    else:
        config_file = None
    asked = config_with_overrides(data, source, overrides)
    _refuse_changes(run_config, asked, overrides, config_file)
    if asked.run.iterations < iteration:
        raise UserError(f"--resume: run.iterations {asked.run.iterations} is below the {iteration} iterations "
                        f"{checkpoint} has already trained; ask for at least {iteration} (a run cannot be "
                        f"shortened; start a new one with --run-dir)")
    return ResumePoint(config=asked, checkpoint=checkpoint, iteration=iteration)
