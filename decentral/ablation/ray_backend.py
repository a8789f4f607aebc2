"""The Ray backend: each (variant, seed) run is one Ray task, on a local Ray started for the call or a cluster.

What a worker needs: the `decentral` package installed in the Python that runs its Ray worker (the same
version as the driver's), and the driver's working directory, with the ablation's output folder under it
or at an absolute path, at the same absolute path: run folders live on a shared file system (NFS or
similar), and a task writes its run folder there directly (config.yaml, metrics.csv, checkpoints/,
train.log, done.json); only a small `RunResult` travels back to the driver. Relative paths in the config
(`connectome.source`, `env.reference`) resolve against that working directory, as they do locally.

A stop request (Ctrl-C on the driver) is a file `<out>/.stop` on that file system: a running task sends its
training process one SIGTERM (it saves a checkpoint), a task that has not started returns at once.
Telemetry is off (RAY_USAGE_STATS_ENABLED=0), a local Ray starts without its dashboard and listens on the
loopback address only; Ray's token authentication is left as Ray configures it (on by default).
"""

from __future__ import annotations

import math
import os
import socket
from pathlib import Path

from decentral.ablation.run import RunJob, RunResult, train_one
from decentral.errors import UserError
from decentral.io import atomic_write_text

LOCAL_OBJECT_STORE_BYTES = 100 * 1024 * 1024  # results are small; Ray's default reserves 30% of memory


def _check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A HOST:PORT with nothing listening fails here in seconds (Ray itself retries for minutes)."""
    if address == "auto" or "://" in address or ":" not in address:
        return
    host, _, port = address.rpartition(":")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except (OSError, ValueError) as error:
        raise UserError(f"--address {address}: no Ray head node answers there ({error})") from None


def _train_task(job: RunJob, cwd: str, stop_file: str) -> RunResult:
    return train_one(job, lambda: os.path.exists(stop_file), cwd=cwd)


class RayBackend:
    name = "ray"

    def __init__(self, address: str | None, jobs: int, stop_file: Path, cpus_per_run: float = 1.0,
                 max_in_flight: int | None = None):
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        if address is None:  # a single-machine Ray: bind to the loopback address, not the network interface
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        try:
            import ray
        except ImportError:
            raise UserError("--backend ray needs Ray: pip install -e '.[ray]'") from None
        self._ray = ray
        if address is not None:
            _check_reachable(address)
        options = dict(log_to_driver=False, configure_logging=False)
        try:
            if address is None:
                ray.init(num_cpus=max(1, math.ceil(jobs * cpus_per_run)), include_dashboard=False,
                         object_store_memory=LOCAL_OBJECT_STORE_BYTES, **options)
            else:
                ray.init(address=address, **options)
        except (ConnectionError, ValueError, RuntimeError) as error:
            where = "a local Ray" if address is None else f"Ray at {address}"
            raise UserError(f"could not start or reach {where}: {error}") from None
        self.stop_file = Path(stop_file)
        self.stop_file.unlink(missing_ok=True)
        # A local Ray has `jobs` runs' CPUs, so it runs `jobs` at once; a cluster schedules every run it is given.
        self.capacity = max(1, jobs) if address is None else (max_in_flight or 1_000_000)
        cluster_runs = int(ray.cluster_resources().get("CPU", 1) // cpus_per_run) or 1
        self.parallel = min(self.capacity, cluster_runs)  # runs at once, for the time estimate
        self._remote = ray.remote(num_cpus=cpus_per_run)(_train_task)
        self._cwd = os.getcwd()

    def submit(self, job: RunJob):
        return self._remote.remote(job, self._cwd, str(self.stop_file))

    def wait(self, handles: list, timeout: float) -> list[tuple[object, RunResult | BaseException]]:
        ready, _ = self._ray.wait(handles, num_returns=len(handles), timeout=timeout)
        out = []
        for handle in ready:
            try:
                out.append((handle, self._ray.get(handle)))
            except Exception as error:  # the task raised (RayTaskError) or its worker died
                out.append((handle, error))
        return out

    def stop(self) -> None:
        atomic_write_text(self.stop_file, "stop requested by the driver\n")

    def close(self) -> None:
        self.stop_file.unlink(missing_ok=True)
        self._ray.shutdown()
