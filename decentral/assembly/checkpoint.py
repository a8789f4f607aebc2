"""Checkpoints: everything `--resume` needs to continue a run exactly, written atomically.

A checkpoint holds rsl_rl's algorithm state (actor and critic, which include the observation
normalisers, and the optimiser, which includes the adaptive learning rate), the iteration, the
schedule phase, the RNG states of torch, numpy and Python, and the controller spec the actor was built
from (so `evaluate` rebuilds the same wiring without re-selecting the connectome).
"""

from __future__ import annotations

import io
import math
import random
import re
import warnings
from pathlib import Path

import numpy as np
import torch

from decentral.assembly.run_identity import check_checkpoint_identity
from decentral.errors import UserError
from decentral.io import atomic_path

CHECKPOINT_RE = re.compile(r"model_(\d+)\.pt$")


def rng_state() -> dict:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def save_checkpoint(path: Path, payload: dict) -> None:
    """`torch.save` to a temporary file, then rename: a crash never leaves a truncated checkpoint.

    Serialised in memory first: saved to a path, torch names the archive's records after the (random) temporary
    file, so the same payload saved twice would differ in bytes (a kept run re-kept would change its checkpoints)."""
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buffer.getvalue())


def checkpoint_path(run_dir: Path, iteration: int) -> Path:
    return Path(run_dir) / "checkpoints" / f"model_{iteration}.pt"


def checkpoints_newest_first(run_dir: Path) -> list[Path]:
    """The run's `checkpoints/model_N.pt` files, highest N first."""
    folder = Path(run_dir) / "checkpoints"
    found = [(int(m.group(1)), p) for p in folder.glob("model_*.pt") if (m := CHECKPOINT_RE.search(p.name))]
    return [p for _, p in sorted(found, reverse=True)]


def latest_checkpoint(run_dir: Path) -> Path | None:
    found = checkpoints_newest_first(run_dir)
    return found[0] if found else None


def remove_stale_temp_files(run_dir: Path) -> list[Path]:
    """Delete the temporary files a process killed mid-write left (`decentral.io.atomic_path` names them
    `.<target>.<random>.tmp`): a checkpoint, the exported policy or config.yaml. The named files beside them
    are all complete, so nothing is lost."""
    run_dir = Path(run_dir)
    patterns = [(run_dir / "checkpoints", ".model_*.tmp"), (run_dir / "checkpoints", ".best.*.tmp"),
                (run_dir / "exported", ".policy.*.tmp"),
                (run_dir, ".config.yaml.*.tmp")]
    removed = []
    for folder, pattern in patterns:
        for stale in folder.glob(pattern):
            stale.unlink(missing_ok=True)
            removed.append(stale)
    return removed


def load_checkpoint(path: Path, expected_kind: str | None = None, training: bool = False) -> dict:
    """Read and validate a checkpoint (`validate_checkpoint`); any problem is one line naming the file."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"checkpoint {path} not found")
    try:
        with warnings.catch_warnings():  # torch.load warns before it hands a TorchScript file to torch.jit.load
            warnings.simplefilter("ignore")
            payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # a truncated or foreign file
        reason = " ".join(str(error).split())[:200]
        raise UserError(f"checkpoint {path} could not be read: {type(error).__name__}: {reason}") from None
    if isinstance(payload, torch.jit.ScriptModule):
        raise UserError(f"{path} is a TorchScript export (like exported/policy.pt), not a training checkpoint; "
                        f"pass a checkpoints/model_N.pt file")
    validate_checkpoint(path, payload, expected_kind=expected_kind, training=training)
    return payload


REQUIRED_KEYS = ("iteration", "algorithm", "controller_kind", "controller_spec", "config")
TRAINING_KEYS = ("critic_state_dict", "optimizer_state_dict")  # in `algorithm`; a stripped checkpoint lacks them


def validate_checkpoint(path: Path, payload, expected_kind: str | None = None, training: bool = False) -> None:
    """Every key a checkpoint needs, of the right type; the controller kind consistent with its config (and with
    `expected_kind`, the run's, when given); an integer iteration; finite weights. `training`: also the critic
    and optimiser state a resume needs (a stripped, pretrained-style checkpoint has only the actor).

    Tensor shapes are checked against the controller spec when the model is built (`check_state_dict`).
    """
    if not isinstance(payload, dict):
        raise UserError(f"checkpoint {path} is not a decentral checkpoint (it holds a {type(payload).__name__})")
    missing = [key for key in REQUIRED_KEYS if key not in payload]
    if missing:
        raise UserError(f"checkpoint {path} is not a decentral checkpoint (missing {', '.join(missing)})")
    iteration = payload["iteration"]
    if isinstance(iteration, bool) or not isinstance(iteration, int) or iteration < 0:
        raise UserError(f"checkpoint {path}: `iteration` must be an integer >= 0, got {_short(iteration)}")
    config = payload["config"]
    if not isinstance(config, dict):
        raise UserError(f"checkpoint {path}: `config` must be a mapping, got {type(config).__name__}")
    kind = payload["controller_kind"]
    brain = config.get("brain") if isinstance(config.get("brain"), dict) else {}
    configured = brain.get("controller", "decentral")
    if not isinstance(kind, str) or kind != configured:
        raise UserError(f"checkpoint {path}: `controller_kind` {_short(kind)} does not match its config's "
                        f"brain.controller {_short(configured)}")
    if expected_kind is not None and kind != expected_kind:
        raise UserError(f"checkpoint {path} holds a `{kind}` controller, but the run is a `{expected_kind}` run; "
                        f"pass a checkpoint of this run (or evaluate/resume the run that checkpoint belongs to)")
    spec = payload["controller_spec"]
    if spec is not None and not isinstance(spec, dict):
        raise UserError(f"checkpoint {path}: `controller_spec` must be a mapping or null, got {type(spec).__name__}")
    algorithm = payload["algorithm"]
    if not isinstance(algorithm, dict) or not isinstance(algorithm.get("actor_state_dict"), dict):
        raise UserError(f"checkpoint {path}: `algorithm` must hold an `actor_state_dict` mapping of tensors")
    if training:
        absent = [key for key in TRAINING_KEYS if not isinstance(algorithm.get(key), dict)]
        if absent or "rng" not in payload:
            raise UserError(f"checkpoint {path} is stripped (actor weights only, like a shipped pretrained "
                            f"controller; no {', '.join(absent) or 'rng'}), so training cannot continue from it; "
                            f"start a new run with --run-dir NEW (evaluate this one with `decentral evaluate`)")
    for group in ("actor_state_dict", "critic_state_dict"):
        state = algorithm.get(group)
        if state is None:
            continue
        if not isinstance(state, dict):
            raise UserError(f"checkpoint {path}: `algorithm.{group}` must be a mapping of tensors")
        for name, value in state.items():
            if not isinstance(value, torch.Tensor):
                raise UserError(f"checkpoint {path}: `algorithm.{group}.{name}` is not a tensor "
                                f"({type(value).__name__})")
            if value.is_floating_point() and not bool(torch.isfinite(value).all()):
                raise UserError(f"checkpoint {path}: `algorithm.{group}.{name}` holds non-finite values (NaN or "
                                f"inf); use an earlier checkpoint")
    if "evaluation" in payload:
        check_best_evaluation(path, payload["evaluation"])


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_best_evaluation(path: Path, evaluation) -> dict:
    """A best.pt's `evaluation` entry: a mapping with a finite `mean_return` (a NaN could never be beaten, so
    best.pt would freeze there), a `gait` mapping if it has one, integer `episodes`/`seed`/`iteration` where
    present. Other keys are kept as they are (later versions add some). Returns the figures with a missing `gait`
    read as not alternating, the form `best_key` ranks."""
    where = f"checkpoint {path}: `evaluation`"
    if not isinstance(evaluation, dict):
        raise UserError(f"{where} must be a mapping of evaluation figures, got {type(evaluation).__name__}")
    mean = evaluation.get("mean_return")
    if not _is_number(mean) or not math.isfinite(mean):
        raise UserError(f"{where}.mean_return must be a finite number, got {_short(mean)}; remove best.pt (or use "
                        f"--checkpoint latest) if it was not written by `decentral train`")
    for key in ("episodes", "seed", "iteration"):
        value = evaluation.get(key)
        if key in evaluation and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
            raise UserError(f"{where}.{key} must be an integer >= 0, got {_short(value)}")
    gait = evaluation.get("gait", {"alternating": 0.0})
    if not isinstance(gait, dict):
        raise UserError(f"{where}.gait must be a mapping of gait measures, got {type(gait).__name__}")
    alternating = gait.get("alternating", 0.0)
    if not _is_number(alternating):
        raise UserError(f"{where}.gait.alternating must be a number, got {_short(alternating)}")
    return {**evaluation, "gait": {**gait, "alternating": alternating}}


def check_state_dict(path: Path, model: torch.nn.Module, state: dict, what: str) -> None:
    """The checkpoint's tensors are exactly the ones `model` (built from the checkpoint's spec) has, shape for
    shape: one line naming the first difference instead of torch's multi-line RuntimeError."""
    expected = model.state_dict()
    missing = [name for name in expected if name not in state]
    extra = [name for name in state if name not in expected]
    if missing or extra:
        detail = f"missing `{missing[0]}`" if missing else f"unexpected `{extra[0]}`"
        more = len(missing) + len(extra) - 1
        raise UserError(f"checkpoint {path}: `algorithm.{what}` does not fit the controller its spec builds "
                        f"({detail}{f' and {more} more' if more else ''})")
    for name, tensor in expected.items():
        if tuple(state[name].shape) != tuple(tensor.shape):
            raise UserError(f"checkpoint {path}: `algorithm.{what}.{name}` has shape {tuple(state[name].shape)}, "
                            f"the controller its spec builds needs {tuple(tensor.shape)}")


def check_checkpoint_in_run(run_dir: Path, checkpoint: Path) -> None:
    """A checkpoint given for RUN_DIR must be one of RUN_DIR's: results are written into and labelled as
    RUN_DIR's, so another run's checkpoint would be reported as this run's."""
    run, file = Path(run_dir).resolve(), Path(checkpoint).resolve()
    if run not in file.parents:
        raise UserError(f"checkpoint {checkpoint} is not in run folder {run_dir}, so its results would be labelled "
                        f"as {run_dir}'s; pass that checkpoint's own run folder as RUN_DIR instead")


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


# -- the best checkpoint ------------------------------------------------------------------------------
# `checkpoints/best.pt` is a whole checkpoint (resumable like model_N.pt) plus an `evaluation` entry: the
# figures of the evaluation during training that made it the best so far. `best.json` beside it repeats those
# figures for people and scripts; best.pt is the record (written first, so a kill between the two leaves a
# best.pt whose figures are its own).

BEST_NAME = "best.pt"


def best_checkpoint_path(run_dir: Path) -> Path:
    return Path(run_dir) / "checkpoints" / BEST_NAME


def save_best_checkpoint(run_dir: Path, payload: dict, evaluation: dict) -> Path:
    """Write `best.pt` (payload + its evaluation) and then `best.json`, each atomically."""
    import json

    from decentral.io import atomic_write_text

    path = best_checkpoint_path(run_dir)
    save_checkpoint(path, {**payload, "evaluation": evaluation})
    atomic_write_text(path.with_suffix(".json"), json.dumps(
        {"iteration": payload["iteration"], "env_steps": payload.get("env_steps"), **evaluation}, indent=2) + "\n")
    return path


def best_evaluation(run_dir: Path) -> dict | None:
    """The evaluation figures stored in the run's `best.pt` (checked: `check_best_evaluation`), or None when it has
    none. A best.pt of another run (`run_identity`) is refused: a resume would take its figures as its best."""
    path = best_checkpoint_path(run_dir)
    if not path.is_file():
        return None
    payload = load_checkpoint(path)
    check_checkpoint_identity(run_dir, path, payload)
    if "evaluation" not in payload:
        return None
    return check_best_evaluation(path, payload["evaluation"])
