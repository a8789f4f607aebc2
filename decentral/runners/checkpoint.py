"""Checkpoints: everything `--resume` needs to continue a run exactly, written atomically.

A checkpoint holds rsl_rl's algorithm state (actor and critic, which include the observation
normalisers, and the optimiser, which includes the adaptive learning rate), the iteration, the
schedule phase, the RNG states of torch, numpy and Python, and the controller spec the actor was built
from (so `evaluate` rebuilds the same wiring without re-selecting the connectome).
"""

from __future__ import annotations

import random
import re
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


def latest_checkpoint(run_dir: Path) -> Path | None:
    folder = Path(run_dir) / "checkpoints"
    found = [(int(m.group(1)), p) for p in folder.glob("model_*.pt") if (m := CHECKPOINT_RE.search(p.name))]
    return max(found)[1] if found else None


def load_checkpoint(path: Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise UserError(f"checkpoint {path} not found")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as error:  # a truncated or foreign file
        raise UserError(f"checkpoint {path} could not be read: {type(error).__name__}: {error}") from None
    missing = {"iteration", "algorithm", "controller_kind"} - set(payload)
    if missing:
        raise UserError(f"checkpoint {path} is not a decentral checkpoint (missing {', '.join(sorted(missing))})")
    return payload
