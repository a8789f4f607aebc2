"""A study's settings against its reference, seed for seed: the standard evaluation of `best.pt` and of the final
checkpoint, falls, the training mean at the end, and the gait, each with Welch's interval, Welch's p and the
exact permutation p (every relabelling of the seeds' means while there are at most 20,000).

Reads the per-run table `benchmarks/learning.py` writes with `--fresh-episodes` (`learning_runs.csv`) and writes
a Markdown table (the first setting is the reference unless `--reference` names another):

    python benchmarks/study_table.py benchmarks/results/coordination_local/learning_runs.csv \
        --out benchmarks/results/coordination_local/study_table.md

`--group-by COLUMN` compares groups of runs by another column of the table instead of by setting (e.g.
`fresh_best.alternating`: the runs whose `best.pt` alternates against those whose does not); the groups then mix
settings and seeds, so their difference is an observation across runs, not a controlled comparison.

`--figures COL[,COL...]` tables only those figures (columns of `FIGURES`, e.g. `fresh_best.mean_return`; the
training mean at the end is `final_training_mean`): only their columns are read and checked, so a column the table
does not use may be empty (a `return_at_2000000` of runs that ended before 2M steps). Without it every figure the
table has is used.

Every figure cell the table uses must be a number: an empty, text or non-finite cell is a one-line error naming the
file, line and column (dropping it would list a seed the statistics did not use; `--figures` leaves the column
out instead). `--out` may replace the input
file only by being another path: it is refused when it is the input itself, a folder or a file this script did not
write; the table is written atomically.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

from decentral.ablation.aggregate import format_interval, format_p  # noqa: E402
from decentral.errors import UserError, run_main  # noqa: E402
from decentral.evaluation.study_runs import finite_column, read_study_runs  # noqa: E402
from decentral.io import atomic_write_text, check_output_file  # noqa: E402
from decentral.statistics import mean_ci, permutation_p, welch  # noqa: E402

#: The permutation p: exact while there are at most this many relabellings, else this many drawn (seeded).
PERMUTATIONS = 20_000
PERMUTATION_SEED = 0
#: The first line of the table this script writes: an existing --out that starts otherwise is not replaced.
HEADER = "Each setting minus"

#: (column of learning_runs.csv, what the row says, decimals); the first must be present, the others may not be.
FIGURES = (("fresh_best.mean_return", "best.pt, standard evaluation", 1),
           ("fresh_latest.mean_return", "end, standard evaluation", 1),
           ("fresh_best.fall_rate", "falls per episode, best.pt", 2),
           ("final_training_mean", "training mean at the end (last 100 episodes)", 1),
           ("fresh_best.hip_phase_R", "hip-hip phase locking R, best.pt", 2),
           ("fresh_best.hip_cross_hz", "hips pass each other (per s), best.pt", 2))


FIGURE_COLUMNS = tuple(column for column, _, _ in FIGURES)
#: The figure made from the table's last `return_at_<steps>` column rather than read from a column of its own.
TRAINING_MEAN = "final_training_mean"


def parse_figures(text: str) -> tuple[str, ...]:
    """`--figures COL[,COL...]`: names of `FIGURES`, each once."""
    names = tuple(name.strip() for name in text.split(","))
    unknown = [name for name in names if name not in FIGURE_COLUMNS]
    if unknown or not all(names):
        raise UserError(f"--figures {text!r}: {'an empty name' if not all(names) else repr(unknown[0])} is not a "
                        f"figure of this table; the figures: {', '.join(FIGURE_COLUMNS)}")
    if len(set(names)) != len(names):
        raise UserError(f"--figures {text!r} names a figure twice")
    return names


def read_runs(path: Path, figures: tuple[str, ...] | None = None) -> pd.DataFrame:
    """The per-run table, every figure cell a finite number (`decentral.evaluation.study_runs`: a one-line error
    names the file, line and column of one that is not), with `final_training_mean` added. `figures` (of
    `FIGURE_COLUMNS`): only those are read, each required; None: the first figure required, every other one the
    table has."""
    if figures is None:
        required, optional = (FIGURE_COLUMNS[0],), tuple(c for c in FIGURE_COLUMNS[1:] if c != TRAINING_MEAN)
    else:
        required, optional = tuple(c for c in figures if c != TRAINING_MEAN), ()
    table = read_study_runs(path, required, optional)
    if figures is not None and TRAINING_MEAN not in figures:
        return table
    # The training mean at the end is the last `return_at_<steps>` column (learning.py's --at).
    at = sorted((c for c in table.columns if c.startswith("return_at_")), key=lambda c: int(c.split("_")[-1]))
    if not at and figures is not None:
        raise UserError(f"{path} has no return_at_<steps> column for {TRAINING_MEAN} (benchmarks/learning.py --at)")
    if at:
        table["final_training_mean"] = finite_column(table, at[-1], path, " (the training mean at the end, the last "
                                                                       "--at of benchmarks/learning.py)")
    return table


def _interval(values: np.ndarray, decimals: int) -> str:
    """`mean [low, high]`; `mean (n/a: one run)` where one run gives no interval."""
    interval = mean_ci(values)
    if interval.n < 2:
        return f"{interval.mean:.{decimals}f} (n/a: one run)"
    return format_interval(interval.mean, interval.low, interval.high, decimals)


def _difference(values: np.ndarray, base: np.ndarray, decimals: int) -> list[str]:
    """The difference [Welch's interval], Welch's p and the permutation p; `n/a` for the interval and both p where
    either side has one run (Welch's interval and test need two per side)."""
    difference, low, high, p = welch(values, base)
    if len(values) < 2 or len(base) < 2:
        return [f"{difference:+.{decimals}f} (n/a: one run)", "n/a", "n/a"]
    return [f"{difference:+.{decimals}f} [{low:+.{decimals}f}, {high:+.{decimals}f}]", format_p(p),
            format_p(permutation_p(values, base, n_resamples=PERMUTATIONS, seed=PERMUTATION_SEED))]


def group_runs(table: pd.DataFrame, column: str) -> pd.DataFrame:
    """The table with `setting` replaced by `<column> = <value>`, so that the groups are compared as settings are."""
    if column not in table.columns:
        raise UserError(f"no column {column!r} to group by (columns: {', '.join(table.columns)})")
    if table[column].isna().any():
        raise UserError(f"column {column!r} has empty cells: every run needs a value to be grouped by")
    values = table[column]
    if values.dtype == bool or set(values.unique()) <= {0.0, 1.0}:
        values = values.astype(bool)
    grouped = table.copy()
    grouped["setting"] = [f"{column} = {value}" for value in values]
    return grouped


def comparison_table(table: pd.DataFrame, reference: str | None = None, by_seed: bool = True,
                     figures: tuple[str, ...] | None = None) -> str:
    """`by_seed`: each setting's runs are its seeds (the study's table); otherwise a group's runs are listed by
    count (`--group-by`: a group mixes settings, so its seeds repeat). `figures`: only those rows (None: every
    figure the table has), in `FIGURES`' order."""
    settings = list(dict.fromkeys(table["setting"]))
    reference = reference or settings[0]
    if reference not in settings:
        raise UserError(f"no setting {reference!r} in the table (settings: {', '.join(settings)})")
    by_setting = {s: table[table["setting"] == s] for s in settings}
    if by_seed:
        by_setting = {s: rows.set_index("seed").sort_index() for s, rows in by_setting.items()}
    seeds = {s: list(rows.index) for s, rows in by_setting.items()}
    unit = "seeds" if by_seed else "runs"
    lines = [f"{HEADER} `{reference}`; per setting the mean over its {unit} [95% Student-t interval], "
             f"the difference with Welch's 95% interval, Welch's p and the permutation p of the {unit}' means "
             f"(exact up to {PERMUTATIONS:,} relabellings, else {PERMUTATIONS:,} drawn by a generator seeded "
             f"{PERMUTATION_SEED}); n/a: one run gives no interval and no p.", "",
             f"| figure | setting | {unit} | mean [95% CI] | minus reference [95% Welch CI] | p (Welch) "
             "| p (permutation) |",
             "|---|---|---|---|---|---|---|"]
    for column, label, decimals in FIGURES:
        if column not in table.columns or (figures is not None and column not in figures):
            continue
        base = by_setting[reference][column].to_numpy(np.float64)
        for setting in settings:
            values = by_setting[setting][column].to_numpy(np.float64)
            members = ", ".join(str(int(s)) for s in seeds[setting]) if by_seed else str(int(np.isfinite(values).sum()))
            row = [label, f"`{setting}`", members, _interval(values, decimals)]
            row += ["", "", ""] if setting == reference else _difference(values, base, decimals)
            lines.append("| " + " | ".join(row) + " |")
    unequal = {s for s in settings if seeds[s] != seeds[reference]} if by_seed else set()
    if unequal:
        lines += ["", f"Not the reference's seeds: {', '.join(sorted(unequal))}."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """The command line (`argv`, default sys.argv); a user error is one line on stderr and exit 2."""
    return run_main("study_table.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, help="a learning_runs.csv of benchmarks/learning.py")
    parser.add_argument("--out", type=Path, required=True, help="the Markdown file to write")
    parser.add_argument("--reference", help="the setting the others are compared with (default: the first; with "
                        "--group-by, `<column> = <value>`)")
    parser.add_argument("--group-by", metavar="COLUMN", help="compare groups of runs by this column, not by setting")
    parser.add_argument("--figures", metavar="COL[,COL...]", type=parse_figures,
                        help=f"table only these figures (of {', '.join(FIGURE_COLUMNS)}); only their columns are "
                             "read and checked (default: every figure the table has)")
    args = parser.parse_args(argv)
    # Before anything is read: --out is not the input, not a folder, not a file of another kind.
    check_output_file(args.out, "--out", is_own=_is_own_table, inputs=(args.runs,))
    table = read_runs(args.runs, args.figures)
    if args.group_by:
        table = group_runs(table, args.group_by)
    text = comparison_table(table, args.reference, by_seed=not args.group_by, figures=args.figures)
    atomic_write_text(args.out, text)
    print(text, end="")
    return 0


def _is_own_table(path: Path) -> bool:
    """An earlier table of this script (it is replaced): a file whose text starts with `HEADER`."""
    try:
        with path.open(encoding="utf-8") as file:
            return file.read(len(HEADER)) == HEADER
    except (OSError, UnicodeDecodeError):
        return False


if __name__ == "__main__":
    sys.exit(main())
