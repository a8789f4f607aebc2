"""An ablation's study: learning curves and the evaluation of every run, with the gait (by default the per-joint
reward-schedule ablation, for which it was first written as schedule_study.py).

    python benchmarks/ablation_study.py [--config configs/ablation_schedule.yaml] [--runs runs/ablation_schedule]
                                        [--episodes 100] [--out benchmarks/results/ablation_schedule]
                                        [--seeds N] [--budget STEPS] [--variants NAME ...]
                                        [--checkpoint best|latest] [--seed 7000000]

For the finished runs of the ablation (`decentral ablate --config CONFIG`, run folders RUNS/<variant>/seed_<s>):

1. the ablation's own tables and learning-curve figure (`decentral.ablation.aggregate`, the first variant as the
   reference, dashed lines where a schedule phase starts): ablation.md / .csv / .png, on the native return that
   the training logs (mean of the last 100 training episodes);
2. a checkpoint of every run evaluated over `--episodes` deterministic episodes on seeds `--seed` + i (default:
   the standard evaluation, 100 episodes on the held-out 7,000,000 + i, as `decentral evaluate`): `--checkpoint` best / latest, by default `decentral evaluate`'s (best.pt
   where a run has one, else the final checkpoint). Native BipedalWalker return, distance walked, falls, and the per-joint imitation score
   (mean r_P and r_V of report eq. 1 per joint over each episode), and the gait measures
   (`decentral.evaluation.gait`: per-joint swing amplitude, the largest time at a joint limit, the hip-hip phase
   difference and its resultant, the symmetry index, alternating or not); per variant the mean over seeds with its
   95% Student-t interval (the circular mean for the phase difference, the count of alternating runs), and each
   variant minus the reference with Welch's interval and p-value (a permutation test for alternating).
   Writes evaluation.md, evaluation.csv (per variant), evaluation_vs_reference.csv, evaluation_runs.csv (per run)
   and imitation.png (per-joint r_P and r_V, mean over seeds and 95% interval);
3. shaped_returns.png: each joint's training reward (its shaped return per episode, mean over the iterations'
   finished episodes, smoothed over 10 iterations) over training, per variant.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.ablation.aggregate import (  # noqa: E402
    RunRef, aggregate, comparison_table, load_curve, phase_changes, variant_table)
from decentral.ablation.spec import load_ablation  # noqa: E402
from decentral.ablation.stats import mean_ci_band  # noqa: E402
from decentral.evaluation.gait import circular_mean, flat_gait  # noqa: E402
from decentral.assembly.policy import load_trained_policy  # noqa: E402
from decentral.config.seed_blocks import STANDARD_EPISODES, STANDARD_SEED  # noqa: E402
from decentral.evaluation.rollout import default_workers, run_episodes, summarise  # noqa: E402
from decentral.io import atomic_write_text, save_png  # noqa: E402
from envs.joint_walker.spec import AGENTS  # noqa: E402

GAIT_FIGURES = {  # gait columns (decentral.evaluation.gait.flat_gait) with a linear mean; the phase is circular
    **{f"swing.{agent}": (f"swing amplitude {agent} (rad)", "welch") for agent in AGENTS},
    "at_limit.max": ("largest time at a joint limit", "welch"),
    "hip_phase_R": ("hip phase resultant", "welch"),
    "symmetry": ("symmetry index", "welch"),
    "hip_cross_hz": ("hips pass each other (per s)", "welch"),
    "hip_offset": ("mean hip_0 - hip_1 (rad)", "welch"),
    "alternating": ("alternating (fraction of runs)", "permutation"),
}
FIGURES = {  # column -> (label, test of its p-value), as decentral.ablation.aggregate.FIGURES
    "eval_return": ("native return (evaluation)", "welch"),
    "distance": ("distance walked", "welch"),
    "fall_rate": ("falls per episode", "welch"),
    **{f"{term}.{agent}": (f"imitation r_{term[0].upper()} {agent}", "welch")
       for agent in AGENTS for term in ("pose", "velocity")},
    **GAIT_FIGURES,
}


def evaluate_run(ref: RunRef, episodes: int, checkpoint: str | None = None, seed: int = STANDARD_SEED) -> dict:
    policy = load_trained_policy(ref.run_dir, checkpoint)
    summary = summarise(run_episodes(policy, [seed + i for i in range(episodes)],
                                     workers=default_workers(episodes)))
    row = {"variant": ref.variant, "seed": ref.seed, "iteration": policy.iteration,
           "eval_return": summary["mean_return"], "distance": summary["mean_distance"],
           "fall_rate": summary["falls"] / summary["episodes"], "episodes": summary["episodes"]}
    for agent, terms in summary["imitation"].items():
        row.update({f"{term}.{agent}": value for term, value in terms.items()})
    row.update(flat_gait(summary["gait"]))
    return row


def _cell(mean: float, low: float, high: float, digits: int) -> str:
    if np.isnan(low):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def _variant_cell(variant: pd.Series, column: str, digits: int) -> str:
    """A variant's mean of `column` over seeds with its 95% interval (variant_table's columns)."""
    return _cell(variant[f"{column}_mean"], variant[f"{column}_ci95_low"], variant[f"{column}_ci95_high"], digits)


def gait_markdown(variants: pd.DataFrame, per_run: pd.DataFrame) -> list[str]:
    """The gait table: per variant the mean over seeds [95% interval] and the runs that alternate."""
    lines = ["", "Gait (`decentral.evaluation.gait`, each run's mean over its evaluation episodes' steady part): "
             "swing = 5th-95th percentile range of the angle; at limit = the largest fraction of steps a joint "
             "spends within 0.05 rad of a limit; hip phase = circular mean over seeds of hip_0's minus hip_1's "
             "Hilbert phase (pi = alternating), R = its mean resultant length; symmetry index 0 = symmetric; "
             "hips pass = how often per second the hips pass each other; mean hip_0 - hip_1 = the gap between "
             "the hips' mean angles; alternating = runs meeting issue 21's "
             "criteria (both hips swing >= 0.5 rad, phase within pi +- pi/4 with R >= 0.6, no joint at a limit "
             "> 20% of the time, the hips pass each other >= 0.5 times per second).", "",
             "| variant | swing hip_0 | swing hip_1 | swing knee_0 | swing knee_1 | at limit | hip phase (rad) | R | "
             "symmetry | hips pass (per s) | mean hip_0 - hip_1 (rad) | alternating |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, v in variants.iterrows():
        phases = per_run.loc[per_run["variant"] == v["variant"], "hip_phase"].dropna()
        phase = f"{circular_mean(phases.to_numpy())[0]:.2f}" if len(phases) else "n/a"
        runs = per_run.loc[per_run["variant"] == v["variant"], "alternating"]
        cells = [_variant_cell(v, c, 2)
                 for c in ("swing.hip_0", "swing.hip_1", "swing.knee_0", "swing.knee_1", "at_limit.max")]
        cells += [phase] + [_variant_cell(v, c, 2) for c in ("hip_phase_R", "symmetry", "hip_cross_hz", "hip_offset")]
        lines.append(f"| {v['variant']} | " + " | ".join(cells) + f" | {int(runs.sum())} of {len(runs)} |")
    return lines


def to_markdown(variants: pd.DataFrame, comparisons: pd.DataFrame, reference: str, header: str,
                per_run: pd.DataFrame) -> str:
    lines = [header, "", "| variant | seeds | native return | distance | falls per episode | imitation r_P "
             "(hip_0, knee_0, hip_1, knee_1) |", "|---|---|---|---|---|---|"]
    for _, v in variants.iterrows():
        pose = ", ".join(f"{v[f'pose.{a}_mean']:.2f}" for a in AGENTS)
        lines.append(f"| {v['variant']} | {v['seeds']} | "
                     + " | ".join(_variant_cell(v, c, d)
                                  for c, d in (("eval_return", 1), ("distance", 1), ("fall_rate", 2)))
                     + f" | {pose} |")
    lines += ["", "Mean over seeds [95% Student-t interval]; each seed's value is the mean over its evaluation "
              "episodes."]
    lines += gait_markdown(variants, per_run)
    lines += ["", f"Each variant minus `{reference}` (Welch's t interval; two-sided p of Welch's test, of a "
              "permutation test for alternating):", "",
              "| variant | figure | difference [95% CI] | p |", "|---|---|---|---|"]
    for _, c in comparisons.iterrows():
        digits = 3 if "." in c["figure"] or c["figure"] in GAIT_FIGURES else 1
        lines.append(f"| {c['variant']} | {FIGURES[c['figure']][0]} | "
                     f"{_cell(c['difference'], c['ci95_low'], c['ci95_high'], digits)} | "
                     f"{'n/a' if np.isnan(c['p_value']) else format(c['p_value'], '.3f')} |")
    return "\n".join(lines) + "\n"


def imitation_figure(variants: pd.DataFrame, out: Path) -> Path:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    width = 0.8 / len(variants)
    x = np.arange(len(AGENTS))
    for ax, term in zip(axes, ("pose", "velocity")):
        for k, (_, v) in enumerate(variants.iterrows()):
            mean = np.array([v[f"{term}.{a}_mean"] for a in AGENTS])
            low = np.array([v[f"{term}.{a}_ci95_low"] for a in AGENTS])
            high = np.array([v[f"{term}.{a}_ci95_high"] for a in AGENTS])
            err = None if np.isnan(low).any() else np.vstack([mean - low, high - mean])
            ax.bar(x + (k - (len(variants) - 1) / 2) * width, mean, width, yerr=err, capsize=2, label=v["variant"])
        ax.set(xticks=x, xticklabels=AGENTS, title=f"imitation r_{term[0].upper()} ({term}), evaluation",
               ylim=(0, 1))
    axes[0].set_ylabel("mean over steps (95% interval over seeds)")
    axes[1].legend(fontsize=8)
    return save_png(fig, out)


def _smoothed(curve: pd.DataFrame, column: str, grid: np.ndarray) -> np.ndarray:
    """The column's mean over the episodes of the last 10 iterations that finished one, on the env-step grid."""
    rows = curve[curve[column].notna()]
    smooth = rows[column].rolling(10, min_periods=1).mean()
    return np.interp(grid, rows["env_steps"], smooth, left=np.nan)


def shaped_return_figure(runs: dict[str, list[RunRef]], out: Path) -> Path:
    """Each joint's training reward (its shaped return: what that agent maximises) over training, per variant."""
    fig, axes = plt.subplots(1, len(AGENTS), figsize=(16, 3.8), sharey=True)
    for variant, refs in runs.items():
        curves = [load_curve(r) for r in refs]
        grid = np.linspace(0, min(c["env_steps"].iloc[-1] for c in curves), 200)
        for ax, agent in zip(axes, AGENTS):
            values = np.array([_smoothed(c, f"shaped_return.{agent}", grid) for c in curves])
            mean = values.mean(0)
            line, = ax.plot(grid, mean, label=variant)
            if len(refs) > 1:
                ax.fill_between(grid, *mean_ci_band(values), color=line.get_color(), alpha=0.15)
            for step in phase_changes(curves[0]):
                ax.axvline(step, color=line.get_color(), linestyle="--", linewidth=1, alpha=0.6)
            ax.set(title=f"{agent}: training reward per episode", xlabel="env steps")
    axes[0].set_ylabel("shaped return (mean over seeds, 95% band)")
    axes[-1].legend(fontsize=8)
    return save_png(fig, out, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=REPO / "configs" / "ablation_schedule.yaml")
    parser.add_argument("--runs", type=Path, default=REPO / "runs" / "ablation_schedule")
    parser.add_argument("--episodes", type=int, default=STANDARD_EPISODES)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "ablation_schedule")
    parser.add_argument("--seeds", type=int, default=None, help="as `decentral ablate --seeds`")
    parser.add_argument("--budget", type=int, default=None, help="as `decentral ablate --budget`")
    parser.add_argument("--variants", nargs="+", default=None, help="as `decentral ablate --variants`")
    parser.add_argument("--checkpoint", choices=("best", "latest"), default=None,
                        help="which checkpoint to evaluate (default: best.pt where a run has one, else the latest)")
    parser.add_argument("--seed", type=int, default=STANDARD_SEED, help="seed of the first evaluation episode")
    args = parser.parse_args()
    spec = load_ablation(args.config, seeds=args.seeds, budget=args.budget, variants=args.variants)
    iterations = spec.iterations(spec.config(next(iter(spec.variants)), 0))
    runs = {v: [RunRef(v, s, args.runs / v / f"seed_{s}", iterations) for s in range(spec.seeds)]
            for v in spec.variants}
    reference = next(iter(runs))
    header = (f"`decentral ablate --config {args.config.relative_to(REPO) if args.config.is_relative_to(REPO) else args.config}`: "
              f"{spec.seeds} seeds per variant (run.seed = brain.seed = s, the same for every variant), "
              f"{spec.budget:,} env steps ({iterations} iterations) per run, threshold {spec.threshold:g} on the "
              "native return.")
    aggregate(runs, spec.threshold, args.out, reference=reference, header=header)
    rows = []
    for refs in runs.values():
        for ref in refs:
            rows.append(evaluate_run(ref, args.episodes, args.checkpoint, args.seed))
            print(f"evaluated {ref.variant} seed {ref.seed}: native return {rows[-1]['eval_return']:.1f}, "
                  f"distance {rows[-1]['distance']:.1f}, falls {rows[-1]['fall_rate']:.2f}, alternating "
                  f"{bool(rows[-1]['alternating'])}", flush=True)
    per_run = pd.DataFrame(rows)
    variants = variant_table(per_run, FIGURES)
    comparisons = comparison_table(per_run, reference, FIGURES)
    atomic_write_text(args.out / "evaluation_runs.csv", per_run.to_csv(index=False))
    atomic_write_text(args.out / "evaluation.csv", variants.to_csv(index=False))
    atomic_write_text(args.out / "evaluation_vs_reference.csv", comparisons.to_csv(index=False))
    which = {"best": "best.pt of each run", "latest": "Final checkpoints",
             None: "best.pt where a run has one, else its final checkpoint"}[args.checkpoint]
    command = " ".join(sys.argv[1:]) or f"--episodes {args.episodes}"
    eval_header = (f"{which}, {args.episodes} deterministic episodes each (seeds {args.seed}-{args.seed + args.episodes - 1}); "
                   f"made by `python benchmarks/ablation_study.py {command}`.")
    atomic_write_text(args.out / "evaluation.md", to_markdown(variants, comparisons, reference, eval_header, per_run))
    imitation_figure(variants, args.out / "imitation.png")
    shaped_return_figure(runs, args.out / "shaped_returns.png")
    print((args.out / "ablation.md").read_text())
    print((args.out / "evaluation.md").read_text())


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/ablation_study.py", lambda argv: main()))
