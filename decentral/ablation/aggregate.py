"""Aggregate ablation runs: a table of mean +- 95% CI over seeds, and learning curves with bands."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from decentral.io import atomic_path, atomic_write_text  # noqa: E402

# Two-sided 95% Student-t quantiles for 1..30 degrees of freedom (normal beyond).
_T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
        2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
        2.045, 2.042]


def mean_ci95(values: list[float]) -> tuple[float, float]:
    """Mean and half-width of the 95% t-interval (NaN half-width for a single seed); NaNs are ignored."""
    x = np.asarray([v for v in values if v == v], dtype=float)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) == 1:
        return float(x[0]), float("nan")
    t = _T95[len(x) - 2] if len(x) - 1 <= len(_T95) else 1.96
    return float(x.mean()), float(t * x.std(ddof=1) / math.sqrt(len(x)))


def run_figures(metrics_csv: Path, threshold: float) -> dict[str, float]:
    data = pd.read_csv(metrics_csv)
    returns = data["mean_return"].to_numpy(dtype=float)
    tail = returns[-max(1, math.ceil(0.1 * len(returns))):]
    reached = data["env_steps"][data["mean_return"] >= threshold]
    return {
        "final_return": float(returns[-1]),
        "last10_return": float(np.nanmean(tail)) if np.isfinite(tail).any() else float("nan"),
        "steps_to_threshold": float(reached.iloc[0]) if len(reached) else float("nan"),
    }


def aggregate(runs: dict[str, list[Path]], threshold: float, out: Path) -> pd.DataFrame:
    rows = []
    for variant, dirs in runs.items():
        per_run = [run_figures(d / "metrics.csv", threshold) for d in dirs]
        row = {"variant": variant, "seeds": len(dirs)}
        for key in ("final_return", "last10_return", "steps_to_threshold"):
            mean, half = mean_ci95([r[key] for r in per_run])
            row[f"{key}_mean"], row[f"{key}_ci95"] = mean, half
        row["reached_threshold"] = sum(r["steps_to_threshold"] == r["steps_to_threshold"] for r in per_run)
        rows.append(row)
    table = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "ablation.csv", table.to_csv(index=False))
    atomic_write_text(out / "ablation.md", to_markdown(table, threshold))
    learning_curves(runs, out / "ablation.png")
    return table


def _pm(mean: float, half: float, digits: int = 1) -> str:
    if mean != mean:
        return "not reached"
    return f"{mean:.{digits}f}" + (f" ± {half:.{digits}f}" if half == half else "")


def to_markdown(table: pd.DataFrame, threshold: float) -> str:
    lines = [
        f"| variant | seeds | final return | return, last 10% | env steps to return {threshold:g} (runs reaching it) |",
        "|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        lines.append(f"| {r['variant']} | {r['seeds']} | {_pm(r['final_return_mean'], r['final_return_ci95'])} | "
                     f"{_pm(r['last10_return_mean'], r['last10_return_ci95'])} | "
                     f"{_pm(r['steps_to_threshold_mean'], r['steps_to_threshold_ci95'], 0)} "
                     f"({r['reached_threshold']}/{r['seeds']}) |")
    return "\n".join(lines) + "\n\nMean ± 95% confidence interval (Student t) over seeds.\n"


def learning_curves(runs: dict[str, list[Path]], out: Path, title: str = "ablation: mean and 95% CI") -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for variant, dirs in runs.items():
        curves = [pd.read_csv(d / "metrics.csv") for d in dirs]
        grid = np.linspace(0, min(c["env_steps"].iloc[-1] for c in curves), 100)
        values = np.array([np.interp(grid, c["env_steps"], c["mean_return"].ffill().fillna(0.0)) for c in curves])
        mean = values.mean(0)
        line, = ax.plot(grid, mean, label=f"{variant} ({len(dirs)} seed{'s' if len(dirs) > 1 else ''})")
        if len(dirs) > 1:
            half = [mean_ci95(list(col))[1] for col in values.T]
            ax.fill_between(grid, mean - half, mean + half, color=line.get_color(), alpha=0.2)
    ax.set(xlabel="env steps", ylabel="mean return (last 100 episodes)", title=title)
    ax.legend(fontsize=8)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out
