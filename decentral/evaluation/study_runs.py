"""A study's per-run table (`learning_runs.csv` of `benchmarks/learning.py`), read for statistics.

One reader for the study scripts (`benchmarks/study_table.py`, `benchmarks/study_points.py`). A table they cannot
use is a one-line `UserError` naming the file and, for a cell, its line and column: an unreadable or empty file, a
header without runs, a missing column, a run without a setting or an integer seed, and a figure cell that is not
a finite number. The last is refused rather than dropped: a mean, interval or p-value over the other runs while
the table still lists the run's seed would report a comparison that was not made.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from decentral.errors import UserError

WHAT = "a learning_runs.csv of benchmarks/learning.py"


def _line(index: int) -> int:
    """The file's line of data row `index` (line 1 is the header)."""
    return index + 2


def _who(table: pd.DataFrame, index: int) -> str:
    setting, seed = table.at[index, "setting"], table.at[index, "seed"]
    return f"line {_line(index)} (setting {setting!r}, seed {seed})"


def read_study_runs(path: str | Path, figures: tuple[str, ...], optional: tuple[str, ...] = ()) -> pd.DataFrame:
    """The table at `path` with columns `setting`, `seed` (int) and `figures` (float, every cell finite); of
    `optional`, the columns present are checked the same way (the others are left out by the caller)."""
    path = Path(path)
    try:
        table = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise UserError(f"{path} is empty; expected {WHAT}") from None
    except (OSError, UnicodeDecodeError, ValueError, pd.errors.ParserError) as error:
        raise UserError(f"{path} cannot be read as {WHAT} ({type(error).__name__})") from None
    for column in ("setting", "seed", *figures):
        if column not in table.columns:
            raise UserError(f"{path} has no column {column} (made by benchmarks/learning.py with --fresh-episodes?)")
    if table.empty:
        raise UserError(f"{path} has a header but no runs; expected one row per run ({WHAT})")
    for index, setting in table["setting"].items():
        if not isinstance(setting, str) or not setting.strip():
            raise UserError(f"{path} line {_line(index)}, column setting: empty; every run needs its setting")
    seeds = pd.to_numeric(table["seed"], errors="coerce")
    for index, seed in seeds.items():
        if not math.isfinite(seed) or seed != int(seed):
            raise UserError(f"{path} line {_line(index)}, column seed: {table.at[index, 'seed']!r} is not an integer "
                            f"seed")
    table["seed"] = seeds.astype(int)
    for column in (*figures, *(c for c in optional if c in table.columns)):
        table[column] = finite_column(table, column, path)
    return table


def finite_column(table: pd.DataFrame, column: str, path: str | Path, what: str = "") -> pd.Series:
    """`table[column]` as floats, or a one-line `UserError` naming the first cell that is text, empty or not
    finite (`what`: said after the column's name, e.g. what the column stands for)."""
    values = pd.to_numeric(table[column], errors="coerce").astype(float)
    for index, value in values.items():
        if not math.isfinite(value):
            raw = table.at[index, column]
            kind = "empty" if raw is None or (isinstance(raw, float) and math.isnan(raw)) or str(raw).strip() == "" \
                else f"{raw!r} is not a finite number"
            raise UserError(f"{path} {_who(table, index)}, column {column}{what}: {kind}; the statistics need a "
                            f"number in every run's cell (remove the run or the column, or re-make the table)")
    return values
