"""Trained controllers shipped with the package, each a small run folder (`decentral evaluate --pretrained NAME`).

A shipped run folder holds `config.yaml`, `metrics.csv` (its training curve), `PROVENANCE.md` (command, seed,
budget, commit, evaluation figures) and one *stripped* checkpoint under `checkpoints/`: the actor's weights,
the controller spec and the config, without the critic and the optimiser state (which only training needs),
so it is small enough for the repository. `ship_run` makes one from a finished run.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import torch

from decentral.assembly.checkpoint import save_checkpoint
from decentral.errors import UserError

PRETRAINED_DIR = Path(__file__).resolve().parent
KEPT_KEYS = ("iteration", "phase", "env_steps", "controller_kind", "controller_spec", "config", "evaluation",
             "run_id")


NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


def check_name(name: str) -> str:
    """A pretrained controller's name is one plain folder name inside the package (letters, digits, `_.-`, not
    starting with a dot or dash): it is joined to `PRETRAINED_DIR` and that folder is replaced, so a name that
    could climb out (`..`, a path) or name the package folder itself (`""`) is refused."""
    if not isinstance(name, str) or not NAME_RE.fullmatch(name) or name in (".", ".."):
        raise UserError(f"pretrained controller name {name!r} must be a plain folder name (letters, digits, _ . -, "
                        f"starting with a letter or digit, at most 64 characters)")
    return name


def available() -> list[str]:
    return sorted(p.name for p in PRETRAINED_DIR.iterdir() if (p / "checkpoints").is_dir())


def pretrained_run_dir(name: str) -> Path:
    """The shipped run folder `name`; a one-line error lists the available ones."""
    folder = PRETRAINED_DIR / name
    if not NAME_RE.fullmatch(name) or name in (".", "..") or not (folder / "checkpoints").is_dir():
        raise UserError(f"no pretrained controller {name!r}; available: {', '.join(available()) or 'none'}")
    return folder


def strip_checkpoint(source: Path, target: Path) -> Path:
    """Write the evaluation part of a training checkpoint (actor, spec, config) to `target`, atomically."""
    payload = torch.load(source, map_location="cpu", weights_only=False)
    stripped = {key: payload[key] for key in KEPT_KEYS if key in payload}
    stripped["algorithm"] = {"actor_state_dict": payload["algorithm"]["actor_state_dict"]}
    save_checkpoint(target, stripped)  # byte-stable: keeping the same run twice writes the same bytes
    return target


def strip_run_folder(run_dir: Path, target: Path) -> Path:
    """A study's finished run, kept small enough for the repository: `config.yaml`, `metrics.csv`, `done.json`,
    `checkpoints/best.json`, `fresh_eval/` and, stripped (`strip_checkpoint`), `checkpoints/best.pt` and the final
    `checkpoints/model_N.pt`: what re-makes the study's tables and re-evaluates its checkpoints. Written into a
    temporary folder beside `target`, then renamed onto it (an older copy is replaced)."""
    from decentral.assembly.checkpoint import best_checkpoint_path, latest_checkpoint

    run_dir, target = Path(run_dir), Path(target)
    final = latest_checkpoint(run_dir)
    if final is None or not (run_dir / "metrics.csv").is_file():
        raise UserError(f"{run_dir} is not a finished run folder (no checkpoint or no metrics.csv)")
    staging = target.parent / f".{target.name}.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    (staging / "checkpoints").mkdir(parents=True)
    for name in ("config.yaml", "metrics.csv", "done.json", "run_id", "checkpoints/best.json"):
        if (run_dir / name).is_file():
            shutil.copy2(run_dir / name, staging / name)
    for checkpoint in {final, best_checkpoint_path(run_dir)}:
        if checkpoint.is_file():
            strip_checkpoint(checkpoint, staging / "checkpoints" / checkpoint.name)
    if (run_dir / "fresh_eval").is_dir():
        shutil.copytree(run_dir / "fresh_eval", staging / "fresh_eval")
    shutil.rmtree(target, ignore_errors=True)
    staging.rename(target)
    return target


def keep_run_folders(pairs) -> list[Path]:
    """`strip_run_folder` for each `(run_dir, target)` pair, skipping a run that already is its target (a study
    re-aggregated from its own kept folders); the kept folders."""
    return [strip_run_folder(run_dir, target) for run_dir, target in pairs
            if Path(target).resolve() != Path(run_dir).resolve()]


def ship_run(run_dir: Path, checkpoint: Path, name: str, provenance: str, figures: dict) -> Path:
    """Copy a finished run into the package as pretrained controller `name` (replacing an older one)."""
    check_name(name)
    folder = PRETRAINED_DIR / name
    if folder.exists() and not (folder / "checkpoints").is_dir():  # only an older shipped controller is replaced
        raise UserError(f"{folder} exists and is not a shipped controller; choose another --name")
    missing = [file for file in ("config.yaml", "metrics.csv") if not (Path(run_dir) / file).is_file()]
    if missing:
        raise UserError(f"{run_dir} is not a finished run folder (no {' or '.join(missing)})")
    staging = PRETRAINED_DIR / f".{name}.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    (staging / "checkpoints").mkdir(parents=True)
    strip_checkpoint(checkpoint, staging / "checkpoints" / checkpoint.name)
    for file in ("config.yaml", "metrics.csv", "run_id"):  # run_id: the checkpoint keeps its run's id
        if (run_dir / file).is_file():
            shutil.copy2(run_dir / file, staging / file)
    (staging / "PROVENANCE.md").write_text(provenance)
    (staging / "provenance.json").write_text(json.dumps(figures, indent=2) + "\n")  # read by the tests
    shutil.rmtree(folder, ignore_errors=True)
    staging.rename(folder)
    return folder
