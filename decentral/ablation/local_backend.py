"""The local backend: runs trained in this machine's processes, `jobs` at a time (threads wait on them)."""

from __future__ import annotations

import concurrent.futures as cf
import os
import threading

from decentral.ablation.run import RunJob, RunResult, train_one


class LocalBackend:
    name = "local"

    def __init__(self, jobs: int):
        self.capacity = self.parallel = max(1, jobs)
        self._stop = threading.Event()
        self._pool = cf.ThreadPoolExecutor(max_workers=self.capacity, thread_name_prefix="ablation-run")
        self._cwd = os.getcwd()

    def submit(self, job: RunJob) -> cf.Future:
        return self._pool.submit(train_one, job, self._stop.is_set, self._cwd)

    def wait(self, handles: list, timeout: float) -> list[tuple[object, RunResult]]:
        done, _ = cf.wait(handles, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return [(handle, handle.result()) for handle in done]

    def stop(self) -> None:
        """Running runs are told to stop (they save a checkpoint); nothing new starts."""
        self._stop.set()

    def close(self) -> None:
        self._pool.shutdown(wait=True)
