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
    """A study's finished run, kept small enough for the repository (~100 KB): `config.yaml`, the training curve
    thinned to the columns a kept run's readers use (`KEPT_METRICS_COLUMNS`, every row, each cell as logged) and
    gzip-compressed as `metrics.csv.gz` (every reader takes it for `metrics.csv`:
    `decentral.evaluation.training_evaluations`), `done.json`, `checkpoints/best.json`, `fresh_eval/` and, stripped
    (`strip_checkpoint`) and compacted (`compact_checkpoint`), `checkpoints/best.pt` and the final
    `checkpoints/model_N.pt`: what re-makes the study's tables and re-evaluates its checkpoints. Written into a
    temporary folder beside `target`, then renamed onto it (an older copy is replaced). The same run kept twice,
    or a kept run kept again, gives the same bytes."""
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
    compress_metrics(metrics, staging / KEPT_METRICS)  # a kept run kept again: thinned already, the same bytes
    for checkpoint in {final, best_checkpoint_path(run_dir)}:
        if checkpoint.is_file():
            compact_checkpoint(strip_checkpoint(checkpoint, staging / "checkpoints" / checkpoint.name))
    if (run_dir / "fresh_eval").is_dir():
        # The cached evaluations of the two kept checkpoints; those of checkpoints not kept (a best.pt replaced by
        # a later one, the final checkpoint of a run continued since) describe nothing in the kept folder.
        kept = (f"{final.stem}_", f"best_{_best_iteration(run_dir)}_")
        shutil.copytree(run_dir / "fresh_eval", staging / "fresh_eval",
                        ignore=lambda _, names: [n for n in names if not n.startswith(kept)])
    shutil.rmtree(target, ignore_errors=True)
    staging.rename(target)
    return target


def _best_iteration(run_dir: Path) -> int | None:
    """The iteration of the run's `checkpoints/best.pt` (its `best.json`), None without one."""
    try:
        return int(json.loads((run_dir / "checkpoints" / "best.json").read_text())["iteration"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


#: A kept run folder's training curve (`strip_run_folder`).
KEPT_METRICS = "metrics.csv.gz"
#: The columns of metrics.csv a kept run keeps (with every row): what the readers of a kept run read, and nothing
#: else (issue 49: a kept run had ~50 KB of per-iteration timings and per-agent losses that nothing reads).
#: - `iteration`, `env_steps`, `mean_return`: every reader (`training_evaluations.CURVE_COLUMNS`: benchmarks/
#:   learning.py's tables and figure, the ablation tables (`decentral.ablation.aggregate`), ablate's reuse check);
#: - `phase`: the ablation figures' phase boundaries and evaluate's training.png;
#: - `loss.value`, `loss.surrogate` and every `shaped_return.*`: evaluate's training.png (and the per-joint
#:   shaped-return figure of benchmarks/ablation_study.py);
#: - every `eval_*`: the evaluations during training (`training_evaluations.evaluation_figures`,
#:   `training_evaluation.best_in_metrics`, learning.py's evaluation panel); logged every `run.eval_interval`
#:   iterations, so they cost little;
#: - `teacher_weight`, `loss.teacher`: the cloning term's weight and loss (docs/results/gait.md's table of it).
#: Dropped: `steps_per_s`, `collect_s`, `learn_s` (timings of the machine that trained; benchmarks/
#: minutes_to_solved.py needs full run folders anyway), `native_reward_per_step`, `episodes`, `episode_length`,
#: `learning_rate`, `action_std`, `clip_param`, `return_std`, `loss.entropy`, `loss.surrogate_agent_*` and the
#: other losses.
KEPT_METRICS_COLUMNS = ("iteration", "env_steps", "phase", "mean_return", "loss.value", "loss.surrogate",
                        "teacher_weight", "loss.teacher")
KEPT_METRICS_PREFIXES = ("shaped_return.", "eval_")
#: The zip entries' time in a compacted checkpoint: fixed, so that the same checkpoint compacts to the same bytes.
ZIP_TIME = (1980, 1, 1, 0, 0, 0)
#: The pickle protocol of a compacted checkpoint's data.pkl (torch.save's default is 2; 4 stores the controller
#: spec's many small tuples and strings in ~70% of the bytes).
PICKLE_PROTOCOL = 4


def kept_metrics_column(name: str) -> bool:
    """Whether a kept run keeps the metrics.csv column `name` (`KEPT_METRICS_COLUMNS`)."""
    return name in KEPT_METRICS_COLUMNS or name.startswith(KEPT_METRICS_PREFIXES)


def thin_metrics(text: str) -> str:
    """metrics.csv's text with only the kept columns (`kept_metrics_column`): every row, each kept cell's text as
    it was logged (no number is re-formatted); thinning a thinned text changes nothing."""
    lines = text.splitlines()
    if not lines:
        return text
    header = lines[0].split(",")
    keep = [i for i, name in enumerate(header) if kept_metrics_column(name)]
    if len(keep) == len(header):
        return text
    rows = []
    for line in lines:
        cells = line.split(",")
        rows.append(",".join(cells[i] for i in keep if i < len(cells)) if line else line)
    return "\n".join(rows) + "\n"


def compress_metrics(source: Path, target: Path) -> Path:
    """`source` (a metrics.csv, or a kept run's metrics.csv.gz) thinned to the kept columns (`thin_metrics`) and
    gzip-compressed into `target`, atomically; byte-stable (no name or time in the gzip header), so a kept
    run's file kept again is written as it was."""
    import gzip
    import io

    from decentral.io import atomic_path

    source = Path(source)
    raw = gzip.decompress(source.read_bytes()) if source.suffix == ".gz" else source.read_bytes()
    text = thin_metrics(raw.decode("utf-8"))
    buffer = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buffer, compresslevel=9, mtime=0) as packed:
        packed.write(text.encode("utf-8"))
    with atomic_path(target) as tmp:
        tmp.write_bytes(buffer.getvalue())
    return Path(target)


def _same(a, b) -> bool:
    """Equal loaded checkpoints: the same keys, types and values, tensors equal in dtype, shape and every value."""
    if type(a) is not type(b):
        return False
    if isinstance(a, torch.Tensor):
        return a.dtype == b.dtype and a.shape == b.shape and torch.equal(a, b)
    if isinstance(a, dict):  # and a state dict's `_metadata`
        return (list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
                and (type(a) is dict or _same(dict(vars(a)), dict(vars(b)))))
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and a != a:
        return b != b
    try:
        import numpy as np

        if isinstance(a, np.ndarray):
            return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    except ImportError:  # pragma: no cover - numpy comes with torch
        pass
    return bool(a == b)


def _one_storage_per_dtype(payload: dict) -> dict:
    """`payload` with its actor's tensors (`algorithm.actor_state_dict`) as views into one storage per dtype, in
    their order: torch.save writes one zip record per storage, and a controller's ~45 small tensors as ~45
    records cost ~5 KB of zip headers. Values, dtypes and shapes are unchanged (`load_state_dict` copies them
    in); a payload already in this form comes out the same."""
    algorithm = payload.get("algorithm")
    actor = algorithm.get("actor_state_dict") if isinstance(algorithm, dict) else None
    if not isinstance(actor, dict) or not all(isinstance(t, torch.Tensor) for t in actor.values()):
        return payload
    views: dict[str, torch.Tensor] = {}
    for dtype in dict.fromkeys(t.dtype for t in actor.values()):
        keys = [k for k, t in actor.items() if t.dtype == dtype]
        flat = torch.cat([actor[k].detach().reshape(-1) for k in keys])
        offset = 0
        for k in keys:
            size = actor[k].numel()
            views[k] = flat[offset:offset + size].view(actor[k].shape)
            offset += size
    import copy

    merged = copy.copy(actor)  # the same mapping type, and its attributes (a state dict's `_metadata`)
    for k in actor:
        merged[k] = views[k]
    return {**payload, "algorithm": {**algorithm, "actor_state_dict": merged}}


def compact_checkpoint(path: Path) -> Path:
    """Rewrite the checkpoint at `path` smaller, with the same contents: re-serialised with pickle protocol
    `PICKLE_PROTOCOL` (torch.save's default 2 spells out the controller spec's small tuples at length), the actor's
    tensors in one storage per dtype (`_one_storage_per_dtype`) and every zip record deflated (torch.save stores
    them uncompressed): a stripped checkpoint shrinks to ~30%. `torch.load`
    reads it back equal (every key and value, every tensor's dtype, shape and values: checked before the file is
    replaced). Byte-stable: the same checkpoint compacts to the same bytes, and compacting a compacted one
    changes nothing."""
    import io
    import zipfile

    from decentral.io import atomic_path

    path = Path(path)
    original = torch.load(path, map_location="cpu", weights_only=False)
    pickled = io.BytesIO()
    torch.save(_one_storage_per_dtype(original), pickled, pickle_protocol=PICKLE_PROTOCOL)  # records: archive/...
    source = zipfile.ZipFile(io.BytesIO(pickled.getvalue()))
    buffer = io.BytesIO()
    with source, zipfile.ZipFile(buffer, "w") as packed:
        for record in source.infolist():
            entry = zipfile.ZipInfo(record.filename, date_time=ZIP_TIME)
            entry.compress_type = zipfile.ZIP_DEFLATED
            entry.external_attr = 0o644 << 16
            packed.writestr(entry, source.read(record), compresslevel=9)
    with zipfile.ZipFile(io.BytesIO(buffer.getvalue())) as check:
        readable = check.testzip() is None
    if not readable or not _same(torch.load(io.BytesIO(buffer.getvalue()), map_location="cpu",
                                            weights_only=False), original):
        raise RuntimeError(f"compacting {path} changed its contents")  # a bug, never a user error
    if buffer.getvalue() != path.read_bytes():
        with atomic_path(path) as tmp:
            tmp.write_bytes(buffer.getvalue())
    return path


def compact_run_folder(folder: Path) -> dict[str, tuple[int, int]]:
    """A kept run folder written before `strip_run_folder` took today's form (a plain `metrics.csv`, or every
    column of it compressed; checkpoints stored, or deflated with torch.save's pickle protocol), brought to that
    form in place: its training curve -> a thinned `metrics.csv.gz` (`compress_metrics`; the kept columns read back
    equal, every row, before the old file is removed) and every `checkpoints/*.pt` compacted
    (`compact_checkpoint`). {file: (bytes before, bytes after)} of the files that changed."""
    import pandas as pd

    from decentral.evaluation.training_evaluations import metrics_file

    folder = Path(folder)
    sizes: dict[str, tuple[int, int]] = {}
    source = metrics_file(folder)
    if source is not None:
        before = source.stat().st_size
        staged = folder / f".{KEPT_METRICS}.thin"
        compress_metrics(source, staged)
        old, new = pd.read_csv(source), pd.read_csv(staged, compression="gzip")
        if list(new.columns) != [c for c in old.columns if kept_metrics_column(c)] or not new.equals(
                old[list(new.columns)]):
            staged.unlink()
            raise RuntimeError(f"{staged} does not read back as {source}'s kept columns")  # a bug, never a user error
        kept = folder / KEPT_METRICS
        if source == kept and staged.read_bytes() == kept.read_bytes():  # in today's form already
            staged.unlink()
        else:
            staged.replace(kept)
            if source != kept:
                source.unlink()
            sizes[source.name] = (before, kept.stat().st_size)
    for checkpoint in sorted((folder / "checkpoints").glob("*.pt")):
        before = checkpoint.read_bytes()
        compact_checkpoint(checkpoint)
        if checkpoint.read_bytes() != before:
            sizes[f"checkpoints/{checkpoint.name}"] = (len(before), checkpoint.stat().st_size)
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
