"""What `decentral ablate` needs of a backend (`Backend`), and the registry of backends by name.

A backend runs `RunJob`s somewhere (this machine's processes, a Ray cluster) and hands back `RunResult`s;
`decentral.ablation.sweep.execute` drives any of them the same way: `submit` while fewer than `capacity` run,
`wait` for some to finish, `stop` on Ctrl-C (running runs save a checkpoint), `close` at the end. Adding a
backend is one module with a class like these and one `register_backend` call below.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from decentral.errors import UserError

if TYPE_CHECKING:  # `decentral --help` lists the backends without importing torch
    from decentral.ablation.run import RunJob, RunResult


@runtime_checkable
class Backend(Protocol):
    name: str
    capacity: int
    """Runs submitted at once at most."""
    parallel: int
    """Runs that actually train at once (for the time estimate)."""

    def submit(self, job: RunJob) -> object:
        """Start `job`; returns a handle for `wait`."""

    def wait(self, handles: list, timeout: float) -> list[tuple[object, RunResult | BaseException]]:
        """The handles that finished within `timeout` seconds, each with its result (or the error it raised)."""

    def stop(self) -> None:
        """Ask running runs to stop (they save a checkpoint); start nothing new."""

    def close(self) -> None:
        """Release what the backend holds (threads, a Ray session)."""


@dataclass(frozen=True)
class BackendOptions:
    """What a backend may be built from (each uses what it needs)."""

    jobs: int
    out: Path
    address: str | None = None
    cpus_per_run: float = 1.0
    max_in_flight: int | None = None


BACKENDS: dict[str, tuple[str, Callable[[BackendOptions], Backend]]] = {}
"""name -> (one-line help, factory)."""


def register_backend(name: str, help: str, factory: Callable[[BackendOptions], Backend]) -> None:
    BACKENDS[name] = (help, factory)


def _local(options: BackendOptions) -> Backend:
    from decentral.ablation.local_backend import LocalBackend

    return LocalBackend(options.jobs)


def _ray(options: BackendOptions) -> Backend:
    from decentral.ablation.ray_backend import RayBackend  # imports Ray only when asked for

    return RayBackend(options.address, options.jobs, options.out.resolve() / ".stop", options.cpus_per_run,
                      options.max_in_flight)


register_backend("local", "processes on this machine (default)", _local)
register_backend("ray", "one Ray task per run, on a local Ray or a cluster (--address)", _ray)


def make_backend(name: str, options: BackendOptions) -> Backend:
    if name not in BACKENDS:
        raise UserError(f"unknown backend {name!r}; expected one of {', '.join(BACKENDS)}")
    backend = BACKENDS[name][1](options)
    missing = [member for member in ("name", "capacity", "parallel", "submit", "wait", "stop", "close")
               if not hasattr(backend, member)]
    if missing:  # a new backend that forgot part of the contract fails here, not mid-sweep
        raise TypeError(f"backend {name!r} lacks {', '.join(missing)} of decentral.ablation.backend.Backend")
    return backend


__all__ = ["Backend", "BackendOptions", "BACKENDS", "register_backend", "make_backend"]
