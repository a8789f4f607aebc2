"""Where a connectome comes from: the one decision between the synthetic default and tables on disk.

`connectome.source` in a config and `--source`/`--synthetic` of `decentral connectome` both end in
`open_connectome`, so every command reads a source the same way and says the same thing when it is missing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from decentral.connectome.model import Connectome
from decentral.errors import UserError

SYNTHETIC = "synthetic"


@dataclass(frozen=True)
class ConnectomeRequest:
    """What a command asks for: `source` is `synthetic` or a path (a directory, or one of its table files)."""

    source: str = SYNTHETIC
    min_weight: float = 5
    synthetic_seed: int = 0
    synthetic_legs: int = 2
    neurons: str | Path | None = None
    """Table files overriding those found by name in a path source."""
    edges: str | Path | None = None
    roi_edges: str | Path | None = None
    what: str = "`connectome.source`"
    """How the source was given, for messages (`connectome.source`, --source)."""


def is_synthetic(source: str) -> bool:
    """Whether a `connectome.source` / --source value names the synthetic default rather than a path."""
    return source == SYNTHETIC


def open_connectome(request: ConnectomeRequest) -> Connectome:
    """The `Connectome` `request` names: the synthetic default, or the tables at its path."""
    from decentral.connectome.loader import load_connectome
    from decentral.connectome.synthetic import synthetic_connectome

    if is_synthetic(request.source):
        if request.neurons or request.edges or request.roi_edges:
            raise UserError("--neurons/--edges/--roi-edges need --source")
        return synthetic_connectome(seed=request.synthetic_seed, legs=request.synthetic_legs,
                                    min_weight=request.min_weight)
    path = Path(request.source).expanduser()
    if not path.exists():
        raise UserError(f"{request.what} {request.source}: no such file or directory (a relative path is read from "
                        f"the current directory, {Path.cwd()}); expected a MANC/neuPrint export or `{SYNTHETIC}`")
    return load_connectome(path, min_weight=request.min_weight, neurons=request.neurons, edges=request.edges,
                           roi_edges=request.roi_edges)
