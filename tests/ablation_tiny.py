"""Tiny ablations for the ablation tests: a few iterations of a 4-env config, run through the real CLI."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
# 4 envs x 16 steps = 64 env steps per iteration; episodes end every 16 steps, so returns are logged at once.
# No export at the end: it took half of a tiny run's CPU (~7 of 15 s) and no ablation test reads it
# (tests/e2e/test_onnx_export.py covers it).
TINY_CONFIG = """\
env: {num_envs: 4, max_cycles: 16}
ppo: {num_steps_per_env: 16, num_mini_batches: 2, num_learning_epochs: 1}
run: {iterations: 2, save_interval: 1, progress: false, export: false}
"""
STEPS_PER_ITERATION = 64
TIME_COLUMNS = {"steps_per_s", "collect_s", "learn_s", "eval_s"}  # wall-clock measurements, never equal across runs


def write_ablation(folder: Path, iterations: int = 2, seeds: int = 2, jobs: int = 2,
                   variants: str = "  full: {}\n  no_coordination: {brain.coordination: none}\n",
                   base_extra: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.yaml").write_text(TINY_CONFIG + base_extra)
    spec = folder / "ablation.yaml"
    spec.write_text(f"base: tiny.yaml\nbudget: {iterations * STEPS_PER_ITERATION}\nseeds: {seeds}\n"
                    f"threshold: -50\njobs: {jobs}\nvariants:\n{variants}")
    return spec


# Ray runs its workers, and so the runs they start, at nice 15: beside another xdist worker's tests they would
# get next to no CPU (a 2-iteration run took a minute). At 0 they share the cores as the local backend's runs do.
RAY_AT_NICE_0 = {"RAY_worker_niceness": "0"}


def cli(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    # A generous limit: the tiny runs take seconds on idle cores, minutes on a loaded shared machine.
    return subprocess.run([sys.executable, "-m", "decentral.cli", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **RAY_AT_NICE_0})


def _default_sigint() -> None:
    # A shell starts background jobs with SIGINT ignored, and an ignored signal stays ignored across exec: a
    # suite run in the background (`make test &`) would hand that on, and the Ctrl-C under test would be lost.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_cli(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "decentral.cli", *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=_default_sigint,
                            env={**os.environ, **RAY_AT_NICE_0})


def wait_for(condition, timeout: float = 300.0, what: str = "condition") -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def logged_iterations(run_dir: Path) -> int:
    try:
        return len(pd.read_csv(run_dir / "metrics.csv"))
    except (OSError, pd.errors.EmptyDataError):
        return 0


def metrics_without_time(run_dir: Path) -> pd.DataFrame:
    data = pd.read_csv(run_dir / "metrics.csv")
    return data.drop(columns=[c for c in data.columns if c in TIME_COLUMNS])
