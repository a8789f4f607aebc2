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
    """A study's finished run, kept small enough for the repository: `config.yaml`, the training curve gzip-compressed
    as `metrics.csv.gz` (every reader takes it for `metrics.csv`: `decentral.evaluation.training_evaluations`),
    `done.json`, `checkpoints/best.json`, `fresh_eval/` and, stripped (`strip_checkpoint`) and compacted
    (`compact_checkpoint`), `checkpoints/best.pt` and the final `checkpoints/model_N.pt`: what re-makes the
    study's tables and re-evaluates its checkpoints. Written into a temporary folder beside `target`, then renamed
    onto it (an older copy is replaced). The same run kept twice gives the same bytes."""
    from decentral.assembly.checkpoint import best_checkpoint_path, latest_checkpoint
    from decentral.evaluation.training_evaluations import metrics_file

    run_dir, target = Path(run_dir), Path(target)
    final = latest_checkpoint(run_dir)
    metrics = metrics_file(run_dir)
    if final is None or metrics is None:
        raise UserError(f"{run_dir} is not a finished run folder (no checkpoint or no metrics.csv)")
    staging = target.parent / f".{target.name}.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    (staging / "checkpoints").mkdir(parents=True)
    for name in ("config.yaml", "done.json", "run_id", "checkpoints/best.json"):
        if (run_dir / name).is_file():
            shutil.copy2(run_dir / name, staging / name)
    if metrics.suffix == ".gz":  # a kept run kept again
        shutil.copy2(metrics, staging / KEPT_METRICS)
    else:
        compress_metrics(metrics, staging / KEPT_METRICS)
    for checkpoint in {final, best_checkpoint_path(run_dir)}:
        if checkpoint.is_file():
            compact_checkpoint(strip_checkpoint(checkpoint, staging / "checkpoints" / checkpoint.name))
    if (run_dir / "fresh_eval").is_dir():
        shutil.copytree(run_dir / "fresh_eval", staging / "fresh_eval")
    shutil.rmtree(target, ignore_errors=True)
    staging.rename(target)
    return target


#: A kept run folder's training curve (`strip_run_folder`).
KEPT_METRICS = "metrics.csv.gz"
#: The zip entries' time in a compacted checkpoint: fixed, so that the same checkpoint compacts to the same bytes.
ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def compress_metrics(source: Path, target: Path) -> Path:
    """`source` (a metrics.csv) gzip-compressed into `target`, atomically; byte-stable (no name or time in the
    gzip header)."""
    import gzip
    import io

    from decentral.io import atomic_path

    buffer = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buffer, compresslevel=9, mtime=0) as packed:
        packed.write(Path(source).read_bytes())
    with atomic_path(target) as tmp:
        tmp.write_bytes(buffer.getvalue())
    return Path(target)


def compact_checkpoint(path: Path) -> Path:
    """Rewrite the checkpoint at `path` with its zip records deflated (torch.save stores them uncompressed; a
    stripped checkpoint shrinks to ~45%); `torch.load` reads either, record names and contents are unchanged (each
    record's CRC is checked against the original before the file is replaced). Byte-stable: the same checkpoint
    compacts to the same bytes, and compacting a compacted one changes nothing."""
    import io
    import zipfile

    from decentral.io import atomic_path

    path = Path(path)
    source = zipfile.ZipFile(path)
    buffer = io.BytesIO()
    with source, zipfile.ZipFile(buffer, "w") as packed:
        for record in source.infolist():
            entry = zipfile.ZipInfo(record.filename, date_time=ZIP_TIME)
            entry.compress_type = zipfile.ZIP_DEFLATED
            entry.external_attr = 0o644 << 16
            packed.writestr(entry, source.read(record), compresslevel=9)
        originals = {r.filename: r.CRC for r in source.infolist()}
    with zipfile.ZipFile(io.BytesIO(buffer.getvalue())) as check:
        if check.testzip() is not None or {r.filename: r.CRC for r in check.infolist()} != originals:
            raise RuntimeError(f"compacting {path} changed a record")  # a bug, never a user error
    with atomic_path(path) as tmp:
        tmp.write_bytes(buffer.getvalue())
    return path


def compact_run_folder(folder: Path) -> dict[str, tuple[int, int]]:
    """A kept run folder written before `strip_run_folder` compressed (plain `metrics.csv`, stored checkpoints),
    brought to today's form in place: `metrics.csv` -> `metrics.csv.gz` (its rows read back equal before the plain
    file is removed) and every `checkpoints/*.pt` compacted. {file: (bytes before, bytes after)}."""
    import pandas as pd

    folder = Path(folder)
    sizes: dict[str, tuple[int, int]] = {}
    plain = folder / "metrics.csv"
    if plain.is_file():
        packed = compress_metrics(plain, folder / KEPT_METRICS)
        if not pd.read_csv(packed).equals(pd.read_csv(plain)):
            packed.unlink()
            raise RuntimeError(f"{packed} does not read back as {plain}")  # a bug, never a user error
        sizes["metrics.csv"] = (plain.stat().st_size, packed.stat().st_size)
        plain.unlink()
    for checkpoint in sorted((folder / "checkpoints").glob("*.pt")):
        before = checkpoint.stat().st_size
        compact_checkpoint(checkpoint)
        sizes[f"checkpoints/{checkpoint.name}"] = (before, checkpoint.stat().st_size)
    return sizes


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
