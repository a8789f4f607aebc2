"""A run's evaluations during training, read back from its metrics.csv (`eval_*` columns).

Tables of learning runs (`benchmarks/learning.py`, the ablation tables) report these next to the training
mean: the best evaluation (the return of `checkpoints/best.pt`, selected on the evaluation seeds, so an
optimistic estimate), the final one (the policy at the end of the run) and the env steps to the first
evaluation at or above a threshold. Every run of a study is evaluated on the same seeds (`run.eval_seed`).
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from decentral.errors import UserError

#: A run's training curve: `metrics.csv` as training writes it, or `metrics.csv.gz` in a kept (stripped) run
#: folder (`decentral.pretrained.strip_run_folder` compresses it: a third of the size). Either is read.
METRICS_FILES = ("metrics.csv", "metrics.csv.gz")
#: The columns every reader of a training curve needs.
CURVE_COLUMNS = ("iteration", "env_steps", "mean_return")


def metrics_file(run_dir: str | Path) -> Path | None:
    """The run folder's training curve, `metrics.csv` or else `metrics.csv.gz`; None where it has neither."""
    for name in METRICS_FILES:
        if (Path(run_dir) / name).is_file():
            return Path(run_dir) / name
    return None


def read_metrics(run_dir: str | Path, columns: tuple[str, ...] = CURVE_COLUMNS) -> pd.DataFrame:
    """The run's training curve (plain or gzip-compressed, `metrics_file`), with at least one row and `columns`;
    a one-line `UserError` naming the file otherwise."""
    path = metrics_file(run_dir)
    if path is None:
        raise UserError(f"{run_dir} has no {' or '.join(METRICS_FILES)}: not a training run folder")
    try:
        data = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise UserError(f"{path} is empty; expected a training run's metrics (one row per iteration)") from None
    except (OSError, EOFError, UnicodeDecodeError, ValueError, pd.errors.ParserError) as error:
        raise UserError(f"{path} could not be read as a training run's metrics ({type(error).__name__}: "
                        f"{str(error).splitlines()[0] if str(error) else ''})") from None
    missing = [c for c in columns if c not in data.columns]
    if missing:  # a file of another program copied in, or a run's metrics.csv overwritten
        raise UserError(f"{path} is not a training run's metrics.csv (no column {', '.join(map(repr, missing))}); "
                        f"restore the run's own file or remove the run folder")
    if data.empty:
        raise UserError(f"{path} has a header but no rows: the run logged no iteration (restore the run's own "
                        f"file or remove the run folder)")
    return data

GAIT_COLUMNS = {"alternating": "eval_gait.alternating", "hip_phase": "eval_gait.hip_phase",
                "hip_phase_R": "eval_gait.hip_phase_R", "at_limit_max": "eval_gait.at_limit.max"}


def has_evaluations(curve: pd.DataFrame) -> bool:
    return "eval_return" in curve and curve["eval_return"].notna().any()


def _gait(row: pd.Series, prefix: str) -> dict[str, float]:
    figures = {f"{prefix}_{name}": float(row.get(column, math.nan)) for name, column in GAIT_COLUMNS.items()}
    swings = [float(row.get(f"eval_gait.swing.{hip}", math.nan)) for hip in ("hip_0", "hip_1")]
    # The smaller hip swing (NaN if either is missing: `min` with a NaN depends on the order).
    figures[f"{prefix}_hip_swing_min"] = math.nan if any(map(math.isnan, swings)) else min(swings)
    return figures


def evaluation_figures(curve: pd.DataFrame, threshold: float) -> dict[str, float]:
    """`best_eval_return` (and its env steps, falls), `final_eval_return` (the last evaluation, falls),
    `eval_steps_to_threshold` (censored at the last evaluated step when never reached, `eval_reached` False)
    and the gait of the best and final evaluations; all NaN for a run without evaluations."""
    if not has_evaluations(curve):
        return {"best_eval_return": math.nan, "final_eval_return": math.nan, "eval_steps_to_threshold": math.nan,
                "eval_reached": False}
    evaluated = curve[curve["eval_return"].notna()].reset_index(drop=True)
    best = evaluated.loc[evaluated["eval_return"].idxmax()]  # the first of equal maxima, as best.pt keeps
    final = evaluated.iloc[-1]
    reached = evaluated[evaluated["eval_return"] >= threshold]
    figures = {
        "best_eval_return": float(best["eval_return"]), "best_eval_steps": float(best["env_steps"]),
        "best_eval_falls": float(best["eval_falls"]),
        "final_eval_return": float(final["eval_return"]), "final_eval_steps": float(final["env_steps"]),
        "final_eval_falls": float(final["eval_falls"]),
        "eval_steps_to_threshold": float(reached["env_steps"].iloc[0]) if len(reached)
        else float(final["env_steps"]),
        "eval_reached": bool(len(reached)),
        "evaluations": len(evaluated),
    }
    if "eval_gait.alternating" in curve:
        figures.update(_gait(best, "best"))
        figures.update(_gait(final, "final"))
    return figures
