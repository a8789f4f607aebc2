"""A study's runs as points: per setting, each seed's standard evaluation of `best.pt` (return, and the hip-hip
phase locking R) with the mean over seeds and its 95% Student-t interval, side by side.

Reads the per-run table `benchmarks/learning.py` writes (`learning_runs.csv`, columns `setting`, `seed`,
`fresh_best.mean_return`, `fresh_best.hip_phase_R`, `fresh_best.falls`, `fresh_best.episodes`):

    python benchmarks/study_points.py benchmarks/results/coordination_local/learning_runs.csv \
        --out benchmarks/results/coordination_local/study_points.png

Every plotted cell must be a number (an empty, text or non-finite one is a one-line error naming the file, line
and column); `--out` may not be the input, a folder or an existing file other than a PNG; written atomically.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing

from decentral.errors import run_main  # noqa: E402
from decentral.evaluation.study_runs import read_study_runs  # noqa: E402
from decentral.io import check_output_file, save_png  # noqa: E402
from decentral.statistics import mean_ci  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"

PANELS = (("fresh_best.mean_return", "return (standard evaluation of best.pt)"),
          ("fresh_best.hip_phase_R", "hip-hip phase locking R"))


def read_runs(path: Path) -> pd.DataFrame:
    """The per-run table, every plotted cell a finite number (`decentral.evaluation.study_runs`: a one-line error
    names the file, line and column of one that is not)."""
    return read_study_runs(path, tuple(name for name, _ in PANELS))


def plot(table: pd.DataFrame, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    settings = list(dict.fromkeys(table["setting"]))
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.6))
    rng = np.random.default_rng(0)  # the horizontal jitter only: points of equal value stay apart
    for ax, (column, title) in zip(axes, PANELS):
        for x, setting in enumerate(settings):
            rows = table[table["setting"] == setting]
            values = rows[column].to_numpy(dtype=np.float64)
            xs = x + rng.uniform(-0.12, 0.12, len(values))
            ax.scatter(xs, values, s=22, alpha=0.8, color="C0")
            for point, value, seed in zip(xs, values, rows["seed"]):
                ax.annotate(str(int(seed)), (point + 0.04, value), fontsize=6, color="0.4", va="center")
            interval = mean_ci(values)
            mean, low, high = interval.mean, interval.low, interval.high
            ax.errorbar(x + 0.3, mean, yerr=None if np.isnan(low) else [[mean - low], [high - mean]],
                        fmt="D", color="C3", capsize=4, markersize=5)
        ax.set_xticks(range(len(settings)), settings, rotation=20, ha="right", fontsize=8)
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        if column.endswith("hip_phase_R"):  # a resultant length lies in [0, 1]; a t-interval of 3 may not
            ax.set_ylim(-0.05, 1.05)
    fig.suptitle("each seed (numbered), mean over seeds with its 95% t-interval (red)", fontsize=9)
    fig.tight_layout()
    return save_png(fig, out)


def main(argv: list[str] | None = None) -> int:
    """The command line (`argv`, default sys.argv); a user error is one line on stderr and exit 2."""
    return run_main("study_points.py", _main, argv)


def _main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, help="a learning_runs.csv of benchmarks/learning.py")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    args = parser.parse_args(argv)
    # Before anything is read: --out is not the input, not a folder, not a file other than a PNG (replaced).
    check_output_file(args.out, "--out", is_own=_is_png, inputs=(args.runs,))
    print(f"wrote {plot(read_runs(args.runs), args.out)}")
    return 0


def _is_png(path: Path) -> bool:
    try:
        with path.open("rb") as file:
            return file.read(len(PNG)) == PNG
    except OSError:
        return False


if __name__ == "__main__":
    sys.exit(main())
