"""Checkpoints: everything `--resume` needs to continue a run exactly, written atomically.

A checkpoint holds rsl_rl's algorithm state (actor and critic, which include the observation
normalisers, and the optimiser, which includes the adaptive learning rate), the iteration, the
schedule phase, the RNG states of torch, numpy and Python, and the controller spec the actor was built
from (so `evaluate` rebuilds the same wiring without re-selecting the connectome).
"""

from __future__ import annotations

import random
import re
import warnings
from pathlib import Path

import numpy as np
import torch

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
    """`torch.save` to a temporary file, then rename: a crash never leaves a truncated checkpoint."""
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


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


def load_checkpoint(path: Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise UserError(f"checkpoint {path} not found")
    try:
        with warnings.catch_warnings():  # torch.load warns before it hands a TorchScript file to torch.jit.load
            warnings.simplefilter("ignore")
            payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # a truncated or foreign file
        reason = " ".join(str(error).split())
        raise UserError(f"checkpoint {path} could not be read: {type(error).__name__}: {reason}") from None
    if isinstance(payload, torch.jit.ScriptModule):
        raise UserError(f"{path} is a TorchScript export (like exported/policy.pt), not a training checkpoint; "
                        f"pass a checkpoints/model_N.pt file")
    if not isinstance(payload, dict):
        raise UserError(f"checkpoint {path} is not a decentral checkpoint (it holds a {type(payload).__name__})")
    missing = {"iteration", "algorithm", "controller_kind"} - set(payload)
    if missing:
        raise UserError(f"checkpoint {path} is not a decentral checkpoint (missing {', '.join(sorted(missing))})")
    return payload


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
    """The evaluation figures stored in the run's `best.pt`, or None when it has none."""
    path = best_checkpoint_path(run_dir)
    if not path.is_file():
        return None
    return load_checkpoint(path).get("evaluation")
