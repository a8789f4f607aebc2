"""Train every (variant, seed) of an ablation, reusing finished runs, then aggregate.

Each run is an ordinary `decentral train` in its own process and run folder
(`<out>/<variant>/seed_<s>/`), so an interrupted ablation resumes: finished runs (a `done.json` with the
same budget) are reused, interrupted ones continue from their last checkpoint with `--resume`.
"""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from decentral.ablation.spec import AblationSpec
from decentral.config import save_config
from decentral.errors import UserError
from decentral.io import atomic_write_text
from decentral.runners.checkpoint import latest_checkpoint


def run_dir_for(out: Path, variant: str, seed: int) -> Path:
    return out / variant / f"seed_{seed}"


def is_finished(run_dir: Path, iterations: int) -> bool:
    done = run_dir / "done.json"
    if not done.is_file():
        return False
    try:
        return json.loads(done.read_text()).get("iterations") == iterations
    except json.JSONDecodeError:
        return False


def train_one(spec: AblationSpec, out: Path, variant: str, seed: int, log) -> Path:
    run_dir = run_dir_for(out, variant, seed)
    config = spec.config(variant, seed)
    iterations = config.run.iterations
    if is_finished(run_dir, iterations):
        log(f"{variant} seed {seed}: finished earlier, reused")
        return run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    # The exact config of this run, so it trains (and resumes) from that file alone.
    config.run.progress = False
    config.run.export = False
    save_config(config, run_dir / "config.yaml")
    command = [sys.executable, "-m", "decentral.cli", "train", "--config", str(run_dir / "config.yaml"),
               "--run-dir", str(run_dir)]
    if latest_checkpoint(run_dir) is not None:
        command.append("--resume")
    log(f"{variant} seed {seed}: training {iterations} iterations" + (" (resuming)" if "--resume" in command else ""))
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        tail = (result.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise UserError(f"ablation run {run_dir} failed (exit {result.returncode}): {tail}")
    atomic_write_text(run_dir / "done.json", json.dumps({"iterations": iterations, "variant": variant,
                                                         "seed": seed}) + "\n")
    return run_dir


def run_ablation(spec: AblationSpec, out: Path, log=print) -> dict[str, list[Path]]:
    jobs = [(variant, seed) for variant in spec.variants for seed in range(spec.seeds)]
    with ThreadPoolExecutor(max_workers=spec.jobs) as pool:
        futures = {job: pool.submit(train_one, spec, out, *job, log) for job in jobs}
        runs: dict[str, list[Path]] = {variant: [] for variant in spec.variants}
        for (variant, _), future in futures.items():
            runs[variant].append(future.result())
    return runs
