"""Train every (variant, seed) of an ablation on a backend (local processes or Ray), reusing finished runs.

Ctrl-C (or SIGTERM) stops the sweep: no queued run starts, each running run is told to stop and saves a
checkpoint, and the sweep waits for them, then raises KeyboardInterrupt (exit 130). Re-running the same
command continues.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections import deque
from collections.abc import Callable
from pathlib import Path

from decentral.ablation.backend import Backend, BackendOptions, make_backend
from decentral.ablation.aggregate import RunRef
from decentral.ablation.progress import Progress
from decentral.ablation.run import (RunJob, RunResult, check_metrics_rows, check_not_training, check_same_config, plan,
                                    run_dir_for, train_one, trained_iterations)
from decentral.ablation.spec import AblationSpec
from decentral.errors import UserError


def make_jobs(spec: AblationSpec, out: Path) -> list[RunJob]:
    jobs = []
    # Seed-major: every variant's seed 0, then every variant's seed 1, ...; an ablation stopped part-way
    # then has (nearly) the same seeds for every variant.
    for seed in range(spec.seeds):
        for variant in spec.variants:
            config = spec.config(variant, seed)
            config.run.progress = False
            config.run.export = False
            jobs.append(RunJob(variant, seed, run_dir_for(out.resolve(), variant, seed), config))
    return jobs


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM stops the sweep the way Ctrl-C does (default SIGTERM would orphan the training processes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handle(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handle)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def execute(backend: Backend, jobs: list[RunJob], progress: Progress, log: Callable[[str], None]
            ) -> tuple[list[RunResult], bool]:
    """Run `jobs` on `backend`, at most `backend.capacity` at once; returns (results, interrupted)."""
    pending, running = deque(jobs), {}
    results: list[RunResult] = []
    interrupted = False
    with _sigterm_as_interrupt():
        try:
            while pending or running:
                try:
                    while pending and len(running) < backend.capacity:
                        job = pending.popleft()
                        running[backend.submit(job)] = job
                    for handle, outcome in backend.wait(list(running), timeout=0.5):
                        job = running.pop(handle)
                        if not isinstance(outcome, RunResult):
                            outcome = RunResult(job.variant, job.seed, "failed", trained_iterations(job.run_dir),
                                                message=f"{type(outcome).__name__}: {outcome}")
                        results.append(outcome)
                        progress.record(outcome, job.iterations)
                except KeyboardInterrupt:
                    if interrupted:
                        log(f"still waiting for {len(running)} run(s) to save their checkpoint")
                        continue
                    interrupted = True
                    backend.stop()
                    results += [RunResult(j.variant, j.seed, "not_started", trained_iterations(j.run_dir))
                                for j in pending]
                    log(f"stopping: {len(running)} running run(s) save a checkpoint, {len(pending)} queued run(s) "
                        "will not start")
                    pending.clear()
        finally:
            backend.close()
    return results, interrupted


def run_ablation(spec: AblationSpec, out: Path, backend: str = "local", address: str | None = None,
                 cpus_per_run: float = 1.0, max_in_flight: int | None = None,
                 log: Callable[[str], None] = print) -> dict[str, list[RunRef]]:
    """Train what is missing, then return every run (evaluated at the asked budget) by variant."""
    jobs = make_jobs(spec, out)
    for job in jobs:  # before anything trains: a folder trained with another config, or still training, is an error
        check_same_config(job)
        check_not_training(job.run_dir)
        check_metrics_rows(job)
    progress = Progress(total=len(jobs), parallel=spec.jobs, log=log)
    todo = []
    for job in jobs:
        action, trained = plan(job)
        if action == "reuse":
            progress.record(train_one(job), job.iterations)
        else:
            todo.append(job)
            log(f"{job.name}: " + (f"resuming at iteration {trained} of {job.iterations}" if action == "resume"
                                   else f"training {job.iterations} iterations"))
    results: list[RunResult] = []
    if todo:
        log(f"training {len(todo)} of {len(jobs)} runs on the {backend} backend")
        runner = make_backend(backend, BackendOptions(jobs=spec.jobs, out=out, address=address,
                                                      cpus_per_run=cpus_per_run, max_in_flight=max_in_flight))
        progress.parallel = runner.parallel
        results, interrupted = execute(runner, todo, progress, log)
        if interrupted:
            saved = [r for r in results if r.status == "interrupted"]
            log(f"interrupted: {progress.done} of {len(jobs)} runs finished, {len(saved)} saved at a checkpoint "
                f"({', '.join(f'{r.variant} seed {r.seed} at {r.iterations}' for r in saved) or 'none'}), "
                f"{sum(r.status == 'not_started' for r in results)} not started; run the same command to continue")
            raise KeyboardInterrupt
    failed = [r for r in results if r.status == "failed"]
    if failed:
        raise UserError(f"{len(failed)} of {len(jobs)} ablation runs failed; {failed[0].variant} seed "
                        f"{failed[0].seed}: {failed[0].message}")
    runs: dict[str, list[RunRef]] = {variant: [] for variant in spec.variants}
    for job in jobs:
        runs[job.variant].append(RunRef(job.variant, job.seed, job.run_dir, job.iterations))
    return runs
