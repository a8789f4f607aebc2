"""One (variant, seed) run of an ablation: its folder, whether it is finished, and training it.

Each run is an ordinary `decentral train` in its own process and run folder (`<out>/<variant>/seed_<s>/`),
so an interrupted ablation resumes:
- a run that has trained at least the asked iterations (its `done.json`, or a checkpoint that far) is
  reused and evaluated at the asked budget: the aggregate reads only its first `iterations` rows of
  `metrics.csv`. Nothing in training depends on the total, so these rows are what a run of exactly that
  budget logs; the log line says when a longer run is cut;
- a run with a checkpoint short of the budget continues from it (`train --resume`);
- a run folder whose `config.yaml` differs from the asked config in anything `train --resume` may not change
  (`CHANGEABLE_ON_RESUME`: run.iterations, ...) is an error (it would silently mix two configurations).
The same function trains a run in the local process pool and in a Ray task; `should_stop` is polled while
the training process runs, and when it says stop the process gets one SIGTERM (which `decentral train` handles
like Ctrl-C: it saves a checkpoint and exits). Not SIGINT: a Ray worker blocks SIGINT, and its children inherit
that mask.
"""

from __future__ import annotations

import json
import os
import signal
import site
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from decentral.evaluation.training_evaluations import metrics_file
from decentral.config import Config, config_to_dict, load_config, save_config
from decentral.errors import UserError
from decentral.io import atomic_write_text
from decentral.runners import run_lock
from decentral.assembly.checkpoint import CHECKPOINT_RE, latest_checkpoint
from decentral.assembly.run_identity import CHANGEABLE_ON_RESUME

# May differ between the asked config and a run folder's: what `train --resume` may change (the budget, how the
# run is logged and saved, env worker processes), and `run.name`, which only names the default run folder (an
# ablation always gives the folder); nothing that changes what is learned.
IGNORED_KEYS = set(CHANGEABLE_ON_RESUME) | {"run.name"}


def run_dir_for(out: Path, variant: str, seed: int) -> Path:
    return out / variant / f"seed_{seed}"


@dataclass(frozen=True)
class RunJob:
    variant: str
    seed: int
    run_dir: Path  # absolute, so that a worker with another working directory finds it
    config: Config  # the run's whole config; run.iterations = the budget's iterations

    @property
    def iterations(self) -> int:
        return self.config.run.iterations

    @property
    def name(self) -> str:
        return f"{self.variant} seed {self.seed}"


@dataclass(frozen=True)
class RunResult:
    variant: str
    seed: int
    status: str  # reused | trained | interrupted | not_started | failed
    iterations: int  # iterations the run folder holds now
    final_return: float = float("nan")  # logged mean return at the asked budget's last iteration
    wall_s: float = 0.0  # training time in this call
    message: str = ""


def trained_iterations(run_dir: Path) -> int:
    """Iterations the run folder has trained: the larger of its done.json's and its latest checkpoint's."""
    done = read_done(run_dir) or {}
    last = latest_checkpoint(run_dir)
    from_checkpoint = int(CHECKPOINT_RE.search(last.name).group(1)) if last is not None else 0
    from_done = done.get("iterations", 0)
    return max(from_checkpoint, from_done if isinstance(from_done, int) else 0)


def read_done(run_dir: Path) -> dict | None:
    path = run_dir / "done.json"
    if not path.is_file():
        return None
    try:
        done = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return done if isinstance(done, dict) else None


def _flatten(data: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and value and all(isinstance(k, str) for k in value):
            out.update(_flatten(value, path + "."))
        else:
            out[path] = value
    return out


def check_same_config(job: RunJob) -> None:
    """A run folder trained with another config (but for `IGNORED_KEYS`) must not be reused or resumed."""
    path = job.run_dir / "config.yaml"
    if not path.is_file():
        if trained_iterations(job.run_dir) or metrics_file(job.run_dir) is not None:
            raise UserError(f"run folder {job.run_dir} holds a trained run but no config.yaml, so it cannot be "
                            f"checked against variant `{job.variant}`; restore its config.yaml, remove the folder, "
                            f"or pass --out to start elsewhere")
        return
    try:
        existing = _flatten(config_to_dict(load_config(path)))
    except UserError as error:
        raise UserError(f"run folder {job.run_dir} holds a config that no longer loads ({error}); remove the "
                        f"folder or pass --out to start elsewhere") from None
    wanted = _flatten(config_to_dict(job.config))
    for key in sorted(set(existing) | set(wanted)):
        if key not in IGNORED_KEYS and existing.get(key) != wanted.get(key):
            raise UserError(f"run folder {job.run_dir} was trained with another config (`{key}`: "
                            f"{existing.get(key)!r} there, {wanted.get(key)!r} now); remove the folder or pass "
                            f"--out to start elsewhere")


NUMERIC_COLUMNS = ("iteration", "env_steps", "mean_return")
"""The metrics columns the aggregate computes with: every row must hold a number there (or nothing)."""


def check_metrics_rows(job: RunJob) -> None:
    """Before anything trains: the run folder's metrics.csv (if any) is a training run's, every row a metrics row
    with numbers where the aggregate reads them. A damaged last line (a disk that filled, an editor) would
    otherwise end the ablation in a traceback after every other run has trained."""
    import csv

    from decentral.runners.metrics import check_metrics_file

    path = job.run_dir / "metrics.csv"
    if not path.is_file():
        return
    hint = f"fix or delete that line (or remove the run folder {job.run_dir}), then run the ablation again"
    try:
        check_metrics_file(path)
    except UserError as error:
        raise UserError(f"ablation run {job.name}: {str(error).split('; ')[0]}; {hint}") from None
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return
    columns = {name: rows[0].index(name) for name in NUMERIC_COLUMNS if name in rows[0]}
    for line, row in enumerate(rows[1:], start=2):
        for name, at in columns.items():
            text = row[at].strip() if at < len(row) else ""
            try:
                float(text or "nan")
            except ValueError:
                raise UserError(f"ablation run {job.name}: {path} line {line} has {text[:40]!r} in column `{name}`, "
                                f"expected a number; {hint}") from None


LOCK_HINT = ("is an ablation of it still running (its training processes outlive a kill -9 of the ablation)? "
             "wait for it to end or stop it (kill -TERM saves a checkpoint), then run the ablation again")


def check_not_training(run_dir: Path) -> None:
    """A run folder another process writes into (a `decentral train`, or an ablation killed with kill -9 whose
    training processes run on in their own process group) must not be trained twice."""
    run_lock.check_free(run_dir, LOCK_HINT)


def plan(job: RunJob) -> tuple[str, int]:
    """("reuse" | "resume" | "fresh", iterations the folder holds)."""
    trained = trained_iterations(job.run_dir)
    if trained >= job.iterations:
        return "reuse", trained
    return ("resume" if latest_checkpoint(job.run_dir) is not None else "fresh"), trained


def final_return(run_dir: Path, iterations: int) -> float:
    """The logged mean return at iteration `iterations - 1` (NaN if not logged)."""
    import pandas as pd

    try:
        path = metrics_file(run_dir)  # metrics.csv, or metrics.csv.gz of a kept run
        if path is None:
            return float("nan")
        data = pd.read_csv(path)
        row = data[data["iteration"] == iterations - 1]
        return float(row["mean_return"].iloc[-1]) if len(row) else float("nan")
    except (OSError, KeyError, ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        return float("nan")


def _last_line(log: Path) -> str:
    try:
        lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return "(no output)"
    return lines[-1] if lines else "(no output)"


# The folder this process imported `decentral` (and its sibling `envs`) from.
_CODE_ROOT = Path(__file__).resolve().parents[2]


def same_code_python() -> list[str]:
    """The interpreter for a run's process, without the working directory on its import path.

    `python -m` puts the working directory first on `sys.path`: an ablation started from a checkout of
    another version (or from a snapshot's venv with the working tree as cwd) would train every run on the
    working directory's `decentral` while it schedules, reads and reports them with its own. `-P` (Python
    3.11) leaves it out; `same_code_environment` names the folder this process imported from instead.
    """
    return [sys.executable, "-P"]


def same_code_environment(environment: dict[str, str]) -> dict[str, str]:
    """`environment` with this process's code root first on PYTHONPATH, so the child imports what we did.

    Not when that root is a site-packages folder (an installed wheel): `-P` alone finds the same code there,
    and a site folder ahead of the standard library could shadow it.
    """
    if str(_CODE_ROOT) in _site_folders():
        return environment
    paths = [str(_CODE_ROOT), *filter(None, environment.get("PYTHONPATH", "").split(os.pathsep))]
    return {**environment, "PYTHONPATH": os.pathsep.join(dict.fromkeys(paths))}


def _site_folders() -> set[str]:
    folders = [*site.getsitepackages(), site.getusersitepackages()]
    return {str(Path(folder).resolve()) for folder in folders}


def train_one(job: RunJob, should_stop: Callable[[], bool] = lambda: False, cwd: str | None = None,
              poll_s: float = 0.25) -> RunResult:
    """Train (or resume) one run to its budget in a `decentral train` process; never raises for the run's own
    failure (status "failed", with the last line of its train.log)."""
    action, trained = plan(job)
    if action == "reuse":
        return RunResult(job.variant, job.seed, "reused", trained, final_return(job.run_dir, job.iterations))
    if should_stop():
        return RunResult(job.variant, job.seed, "not_started", trained)
    try:
        run_lock.acquire(job.run_dir, LOCK_HINT)  # held until done.json is written, the child adopts it
    except UserError as error:
        return RunResult(job.variant, job.seed, "failed", trained, message=str(error))
    try:
        return _train_locked(job, action, should_stop, cwd, poll_s)
    finally:
        run_lock.release(job.run_dir)


def _train_locked(job: RunJob, action: str, should_stop: Callable[[], bool], cwd: str | None,
                  poll_s: float) -> RunResult:
    # The exact config of this run, so it trains (and resumes) from that file alone; only `IGNORED_KEYS`
    # can differ from an earlier call's (check_same_config), and `train --resume` accepts those.
    save_config(job.config, job.run_dir / "config.yaml")
    # A fresh run's folder holds this config.yaml and the log (and maybe rows of a run killed before its first
    # checkpoint): `--force` clears the earlier outputs, not the log.
    command = [*same_code_python(), "-m", "decentral.cli", "train", "--config", str(job.run_dir / "config.yaml"),
               "--run-dir", str(job.run_dir), "--resume" if action == "resume" else "--force"]
    log = job.run_dir / "train.log"
    environment, lock_fds = run_lock.child_environment(job.run_dir)
    environment = same_code_environment(environment)
    start = time.monotonic()
    with open(log, "a") as output:
        output.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} {' '.join(command)}\n")
        output.flush()
        # Its own process group: a terminal's Ctrl-C reaches only the ablation, which sends exactly one
        # SIGTERM (a second signal would stop the run without its clean checkpoint).
        process = subprocess.Popen(command, stdout=output, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                   cwd=cwd, process_group=0, env=environment, pass_fds=lock_fds)
        signalled = False
        try:
            while True:
                try:
                    returncode = process.wait(timeout=poll_s)
                    break
                except subprocess.TimeoutExpired:
                    if not signalled and should_stop():
                        process.send_signal(signal.SIGTERM)
                        signalled = True
        except BaseException:  # e.g. a Ray task cancelled: let the run save its checkpoint, then go on
            if not signalled:
                process.send_signal(signal.SIGTERM)
            process.wait()
            raise
        finally:
            run_lock.renote_holder(job.run_dir)
    wall = time.monotonic() - start
    if returncode == 0:
        atomic_write_text(job.run_dir / "done.json", json.dumps({
            "iterations": job.iterations, "env_steps": job.iterations * _batch(job.config),
            "variant": job.variant, "seed": job.seed, "wall_s": round(wall, 1)}) + "\n")
        return RunResult(job.variant, job.seed, "trained", job.iterations, final_return(job.run_dir, job.iterations),
                         wall)
    now = trained_iterations(job.run_dir)
    if signalled:
        return RunResult(job.variant, job.seed, "interrupted", now, wall_s=wall,
                         message=f"saved at iteration {now}")
    return RunResult(job.variant, job.seed, "failed", now, wall_s=wall,
                     message=f"exit {returncode}: {_last_line(log)} (see {log})")


def _batch(config: Config) -> int:
    return config.env.num_envs * config.ppo.num_steps_per_env

