"""Wall-clock minutes (and env steps) to the first evaluation during training that the standard evaluation then
confirms solved, per run.

    python benchmarks/minutes_to_solved.py "runs/recipe_screen/rn_anneal/seed_*" [--threshold 300] [--out CSV]

For each run folder (a full run: its `checkpoints/model_N.pt` are needed, so not a kept, stripped one): the
evaluations during training (`eval_return` in `metrics.csv`, every `run.eval_interval` iterations, on the
`run.eval_seed` block) that read >= `--threshold` are taken in order, and the checkpoint of each (`model_N.pt`,
N = the iterations done) gets the standard evaluation (100 deterministic episodes on the held-out seeds
7,000,000 + i; cached in RUN/fresh_eval/ like `benchmarks/learning.py`'s); the first whose standard mean is
>= `--threshold` is the run's first solved walker. Its wall-clock minutes are the run's own: the sum over the
iterations up to it of the iteration time (`env steps / steps_per_s`) and the evaluation time (`eval_s`), so a
pause between a run's processes (a resume) does not count, but the machine's load during the run does (say what
else ran). Prints one line per run and a table; `--out` writes the CSV.
"""

from __future__ import annotations

import argparse
import glob
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import pandas as pd  # noqa: E402

from decentral.config import load_config  # noqa: E402
from decentral.config.seed_blocks import STANDARD_EPISODES, STANDARD_SEED  # noqa: E402
from decentral.errors import UserError  # noqa: E402
from decentral.evaluation.training_evaluations import read_metrics  # noqa: E402
from decentral.io import atomic_write_text  # noqa: E402

SOLVED = 300.0  # Gymnasium's reward_threshold for BipedalWalker-v3


def wall_minutes(data: pd.DataFrame) -> pd.Series:
    """Cumulative wall-clock minutes after each logged iteration: iteration time plus evaluation time."""
    steps = data["env_steps"].diff().fillna(data["env_steps"].iloc[0])
    seconds = steps / data["steps_per_s"] + data.get("eval_s", pd.Series(0.0, index=data.index)).fillna(0.0)
    return seconds.cumsum() / 60.0


def first_solved(run_dir: Path, threshold: float, episodes: int, seed: int) -> dict:
    from learning import fresh_evaluation

    data = read_metrics(run_dir, ("iteration", "env_steps", "steps_per_s", "eval_return"))
    minutes = wall_minutes(data)
    config = load_config(run_dir / "config.yaml")
    row = {"run": str(run_dir), "seed": int(config.run.seed), "env_steps_total": int(data["env_steps"].iloc[-1]),
           "minutes_total": float(minutes.iloc[-1]), "candidates": 0, "solved_iteration": math.nan,
           "solved_env_steps": math.nan, "solved_minutes": math.nan, "solved_mean": math.nan,
           "solved_falls": math.nan, "solved_eval_return": math.nan}
    for index in data.index[data["eval_return"] >= threshold]:
        done = int(data.at[index, "iteration"]) + 1
        checkpoint = run_dir / "checkpoints" / f"model_{done}.pt"
        if not checkpoint.is_file():
            raise UserError(f"{checkpoint} not found: the evaluation after {done} iterations read "
                            f"{data.at[index, 'eval_return']:.1f}, but its checkpoint is gone (a kept, stripped run "
                            f"folder has only best.pt and the last one; use the full run folder)")
        row["candidates"] += 1
        figures = fresh_evaluation(run_dir, str(checkpoint), episodes, seed)
        if figures["mean_return"] >= threshold:
            row.update(solved_iteration=done, solved_env_steps=int(data.at[index, "env_steps"]),
                       solved_minutes=float(minutes[index]), solved_mean=float(figures["mean_return"]),
                       solved_falls=int(figures["falls"]), solved_eval_return=float(data.at[index, "eval_return"]))
            break
    return row


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run folders or globs of them")
    parser.add_argument("--threshold", type=float, default=SOLVED)
    parser.add_argument("--episodes", type=int, default=STANDARD_EPISODES)
    parser.add_argument("--seed", type=int, default=STANDARD_SEED)
    parser.add_argument("--out", type=Path, default=None, help="write the table as CSV here")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.seed < 0:
        raise UserError(f"--episodes must be >= 1 and --seed >= 0, got {args.episodes} and {args.seed}")
    folders = []
    for pattern in args.runs:
        found = sorted(Path(p) for p in glob.glob(pattern) if (Path(p) / "config.yaml").is_file())
        if not found:
            raise UserError(f"{pattern!r} matches no run folder (a folder with config.yaml)")
        folders += found
    if args.out is not None and (args.out.is_dir() or any(args.out.resolve() == f.resolve() for f in folders)):
        raise UserError(f"--out {args.out} is a folder or one of the runs; give a new .csv path")
    rows = []
    for folder in folders:
        row = first_solved(folder, args.threshold, args.episodes, args.seed)
        rows.append(row)
        if math.isnan(row["solved_minutes"]):
            print(f"{folder}: not solved ({row['candidates']} evaluations >= {args.threshold:g} tried; "
                  f"{row['minutes_total']:.1f} min, {row['env_steps_total']:,} env steps in all)")
        else:
            print(f"{folder}: solved after {row['solved_minutes']:.1f} min, {row['solved_env_steps']:,} env steps "
                  f"(iteration {row['solved_iteration']}: standard evaluation {row['solved_mean']:.1f}, "
                  f"{row['solved_falls']} falls in {args.episodes})")
    if args.out is not None:
        atomic_write_text(args.out, pd.DataFrame(rows).to_csv(index=False))
        print(f"wrote {args.out}")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/minutes_to_solved.py", lambda argv: main()))
