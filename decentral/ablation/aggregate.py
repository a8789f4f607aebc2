"""Aggregate ablation runs: per-run figures, per-variant means with 95% t-intervals, each variant against the
reference (`full`) with Welch's interval and a p-value, and learning curves with 95% bands.

Three figures per run, read from its `metrics.csv` (a kept run's `metrics.csv.gz`), cut at the asked budget's
iteration count:
- `mean_return`: the area under the learning curve per env step, i.e. the mean over all iterations of the
  logged mean return (last 100 episodes), over the iterations that have one;
- `final_return`: the logged mean return at the last iteration;
- `steps_to_threshold`: env steps at the first iteration whose mean return reached the threshold. A run that
  never reaches it is censored at the budget (counted as the budget, a lower bound) and counted in
  `reached`; its p-value is from an exact permutation test on these censored values (ties at the budget are
  handled), the other two figures use Welch's t-test.

Runs that evaluated during training (`run.eval_interval`, the default) add three figures from their
evaluations (`decentral.evaluation.training_evaluations`), on the same evaluation seeds for every run:
`best_eval_return` (the return of `checkpoints/best.pt`; selected on those seeds, so optimistic),
`final_eval_return` (the last evaluation: the policy the run ended with) and `eval_steps_to_threshold`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from decentral.statistics import compare, mean_ci, mean_ci_band  # noqa: E402
from decentral.errors import UserError  # noqa: E402
from decentral.evaluation.training_evaluations import evaluation_figures, metrics_file, read_metrics  # noqa: E402
from decentral.io import atomic_write_text, save_png  # noqa: E402

FIGURES = {  # name -> (label, test of its p-value)
    "mean_return": ("mean return over training", "welch"),
    "final_return": ("final return", "welch"),
    "steps_to_threshold": ("env steps to threshold", "permutation"),
}
EVAL_FIGURES = {  # from the evaluations during training, where every run has them
    "best_eval_return": ("evaluation return of best.pt", "welch"),
    "final_eval_return": ("evaluation return at the end", "welch"),
    "eval_steps_to_threshold": ("env steps to an evaluation at threshold", "permutation"),
}
DIGITS = {"mean_return": 1, "final_return": 1, "steps_to_threshold": 0, "best_eval_return": 1,
          "final_eval_return": 1, "eval_steps_to_threshold": 0}


@dataclass(frozen=True)
class RunRef:
    """One finished run of an ablation, evaluated at `iterations` (the asked budget)."""

    variant: str
    seed: int
    run_dir: Path
    iterations: int


def load_curve(run: RunRef) -> pd.DataFrame:
    """The run's metrics rows for its first `iterations` iterations (a longer run is cut to the budget)."""
    path = metrics_file(run.run_dir) or run.run_dir / "metrics.csv"
    data = read_metrics(run.run_dir)  # metrics.csv, or metrics.csv.gz in a kept run folder
    data = data[data["iteration"] < run.iterations]
    if len(data) < run.iterations:
        raise UserError(f"{path} has {len(data)} iterations, the budget needs {run.iterations}")
    return data


def run_figures(curve: pd.DataFrame, threshold: float) -> dict[str, float]:
    returns = curve["mean_return"].to_numpy(dtype=float)
    steps = curve["env_steps"].to_numpy(dtype=float)
    reached = np.flatnonzero(returns >= threshold)
    return {
        "mean_return": float(np.nanmean(returns)) if np.isfinite(returns).any() else math.nan,
        "final_return": float(returns[-1]),
        "steps_to_threshold": float(steps[reached[0]]) if len(reached) else float(steps[-1]),
        "reached": bool(len(reached)),
        "budget_steps": float(steps[-1]),
        **evaluation_figures(curve, threshold),
    }


def figures_of(per_run: pd.DataFrame) -> dict[str, tuple[str, str]]:
    """FIGURES, plus EVAL_FIGURES when every run evaluated during training."""
    evaluated = "best_eval_return" in per_run and per_run["best_eval_return"].notna().all()
    return {**FIGURES, **EVAL_FIGURES} if evaluated and len(per_run) else dict(FIGURES)


def per_run_table(runs: dict[str, list[RunRef]], threshold: float) -> pd.DataFrame:
    rows = []
    for variant, refs in runs.items():
        for ref in refs:
            rows.append({"variant": variant, "seed": ref.seed, **run_figures(load_curve(ref), threshold),
                         "run_dir": str(ref.run_dir)})
    return pd.DataFrame(rows)


def variant_table(per_run: pd.DataFrame, figures: dict[str, tuple[str, str]] = FIGURES) -> pd.DataFrame:
    """Per variant: seeds, (runs that reached the threshold,) and each figure's mean and 95% t-interval."""
    rows = []
    for variant, group in per_run.groupby("variant", sort=False):
        row: dict = {"variant": variant, "seeds": len(group)}
        if "reached" in group:
            row["reached"] = int(group["reached"].sum())
        if "eval_reached" in group and "eval_steps_to_threshold" in figures:
            row["eval_reached"] = int(group["eval_reached"].sum())
        for figure in figures:
            interval = mean_ci(group[figure])
            row.update({f"{figure}_mean": interval.mean, f"{figure}_ci95_low": interval.low,
                        f"{figure}_ci95_high": interval.high})
        rows.append(row)
    return pd.DataFrame(rows)


def comparison_table(per_run: pd.DataFrame, reference: str,
                     figures: dict[str, tuple[str, str]] = FIGURES) -> pd.DataFrame:
    """Each variant minus `reference`, per figure: difference, its interval, p-value (the figure's test), seeds."""
    base = per_run[per_run["variant"] == reference]
    rows = []
    for variant, group in per_run.groupby("variant", sort=False):
        if variant == reference:
            continue
        for figure, (_, test) in figures.items():
            result = compare(group[figure], base[figure], test=test)
            rows.append({"variant": variant, "figure": figure, "difference": result.difference,
                         "ci95_low": result.low, "ci95_high": result.high, "p_value": result.p_value,
                         "test": result.test, "seeds_for_80pct_power": result.seeds_for_power})
    return pd.DataFrame(rows, columns=["variant", "figure", "difference", "ci95_low", "ci95_high", "p_value",
                                       "test", "seeds_for_80pct_power"])


def aggregate(runs: dict[str, list[RunRef]], threshold: float, out: Path, reference: str = "full",
              header: str = "") -> dict[str, pd.DataFrame]:
    """Write ablation.md, ablation.csv (per variant), ablation_vs_full.csv, ablation_runs.csv, ablation.png."""
    reference = reference if reference in runs else next(iter(runs))
    per_run = per_run_table(runs, threshold)
    figures = figures_of(per_run)
    variants = variant_table(per_run, figures)
    comparisons = comparison_table(per_run, reference, figures)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "ablation_runs.csv", per_run.to_csv(index=False))
    atomic_write_text(out / "ablation.csv", variants.to_csv(index=False))
    atomic_write_text(out / "ablation_vs_full.csv", comparisons.to_csv(index=False))
    atomic_write_text(out / "ablation.md", to_markdown(variants, comparisons, threshold, reference, header, figures))
    learning_curves(runs, out / "ablation.png", threshold=threshold)
    return {"runs": per_run, "variants": variants, "comparisons": comparisons}


# --------------------------------------------------------------------------------------------------
# Markdown


def _number(value: float, digits: int) -> str:
    if value != value:
        return "n/a"
    return f"{value:,.{digits}f}"


def format_interval(mean: float, low: float, high: float, digits: int = 1) -> str:
    """`mean [low, high]` for a table cell (`n/a` for a missing mean, the mean alone without an interval)."""
    if mean != mean:
        return "n/a"
    if low != low:
        return _number(mean, digits)
    return f"{_number(mean, digits)} [{_number(low, digits)}, {_number(high, digits)}]"


def format_p(value: float) -> str:
    """A p-value for a table cell: 3 decimals, scientific below 0.001."""
    if value != value:
        return "n/a"
    return f"{value:.3f}" if value >= 0.001 else f"{value:.1e}"


def _seeds(value: float) -> str:
    return "> 100,000" if math.isinf(value) else f"{int(value):,}"


def to_markdown(variants: pd.DataFrame, comparisons: pd.DataFrame, threshold: float, reference: str,
                header: str = "", figures: dict[str, tuple[str, str]] = FIGURES) -> str:
    digits = DIGITS
    evaluated = "best_eval_return" in figures
    lines = [header.rstrip(), ""] if header else []
    head = ["variant", "seeds", "mean return over training", "final return",
            f"env steps to return {threshold:g} (runs reaching it)"]
    if evaluated:
        head += ["evaluation return of best.pt", "evaluation return at the end",
                 f"env steps to an evaluation of {threshold:g} (runs reaching it)"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in variants.iterrows():
        cells = [format_interval(r[f"{f}_mean"], r[f"{f}_ci95_low"], r[f"{f}_ci95_high"], digits[f]) for f in figures]
        cells[2] += f" ({r['reached']}/{r['seeds']})"
        if evaluated:
            cells[5] += f" ({r['eval_reached']}/{r['seeds']})"
        lines.append(f"| {r['variant']} | {r['seeds']} | " + " | ".join(cells) + " |")
    lines += ["", "Mean over seeds [95% Student-t confidence interval]. Env steps to the threshold: a run that "
                  "never reaches it counts as the budget (censored, so such a mean is a lower bound). Return: the "
                  "mean of the last 100 training episodes (stochastic policy)."
              + (" Evaluation return: deterministic episodes during training on the same evaluation seeds for "
                 "every run (run.eval_seed); best.pt's is selected on those seeds, so it is optimistic."
                 if evaluated else ""), ""]
    if len(comparisons):
        lines += [
            f"Each variant against `{reference}` (variant minus {reference}):",
            "",
            "| variant | figure | difference [95% CI] | p | seeds per variant for 80% power |",
            "|---|---|---|---|---|",
        ]
        for _, r in comparisons.iterrows():
            label = figures[r["figure"]][0]
            cell = format_interval(r["difference"], r["ci95_low"], r["ci95_high"], digits[r["figure"]])
            lines.append(f"| {r['variant']} | {label} | {cell} | {format_p(r['p_value'])} ({r['test']}) | "
                         f"{_seeds(r['seeds_for_80pct_power'])} |")
        lines += ["", "Interval: Welch-Satterthwaite t interval of the difference in mean. p: two-sided; `welch` = "
                      "Welch's t-test, `permutation` = exact permutation test of the difference in mean (all "
                      "relabellings of the seeds). Seeds for 80% power: per group, for a two-sided two-sample "
                      "t-test at alpha 0.05 to detect the measured difference with the measured (pooled) standard "
                      "deviation.", ""]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
# Learning curves


def phase_changes(curve: pd.DataFrame) -> list[float]:
    """Env steps done when a new schedule phase starts (none without a `phase` column).

    A metrics row holds the env steps at the end of its iteration, so a phase that starts at iteration i starts
    at row i - 1's count.
    """
    if "phase" not in curve:
        return []
    phase = curve["phase"].to_numpy()
    changed = np.flatnonzero(phase[1:] != phase[:-1]) + 1
    return [float(curve["env_steps"].iloc[i - 1]) for i in changed]


def learning_curves(runs: dict[str, list[RunRef]], out: Path, threshold: float | None = None,
                    title: str = "ablation: mean over seeds and 95% t-interval") -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.5))
    if threshold is not None:
        ax.axhline(threshold, color="grey", linestyle=":", linewidth=1, label=f"threshold {threshold:g}")
    for variant, refs in runs.items():
        curves = [load_curve(r) for r in refs]
        grid = np.linspace(0, min(c["env_steps"].iloc[-1] for c in curves), 200)
        # A run has no mean return before its first finished episode: NaN there, not a made-up value.
        values = np.array([np.interp(grid, c["env_steps"], c["mean_return"], left=np.nan) for c in curves])
        mean = values.mean(0)
        line, = ax.plot(grid, mean, label=f"{variant} ({len(refs)} seed{'s' if len(refs) > 1 else ''})")
        for step in phase_changes(curves[0]):  # the schedule's phases start at the same step in every seed
            ax.axvline(step, color=line.get_color(), linestyle="--", linewidth=1, alpha=0.6)
        if len(refs) > 1:
            ax.fill_between(grid, *mean_ci_band(values), color=line.get_color(), alpha=0.2)
    ax.set(xlabel="env steps", ylabel="mean return (last 100 episodes)",
           title=title + "\n(dashed: a schedule phase starts, in the variant's colour)")
    ax.legend(fontsize=8)
    return save_png(fig, out)
