"""Learning benchmark: return vs env steps of several settings, per seed, at a fixed budget.

    python benchmarks/learning.py --budget 1000000 --seeds 2 --jobs 2 --out runs/bench_learning \
        --setting default=configs/default.yaml --setting "chunk0=configs/default.yaml:ppo.bptt_chunk_length=0"
    python benchmarks/learning.py --budget 1000000 --out benchmarks/results/bptt \
        --runs "chunk 8 (default)=runs/ablation_coordination/full/seed_*" --runs "chunk 0=runs/bench_bptt/chunk0/seed_*"

`--setting LABEL=CONFIG[:key=value,key=value]` trains (variant LABEL, seed s) as an ordinary `decentral train`
run under OUT/LABEL/seed_<s>/ with run.seed = brain.seed = s, the same seeds for every setting (finished runs
are reused, interrupted ones resume: the ablation machinery). `--runs LABEL=GLOB` adds finished run folders as
they are (no training; the seed is read from each folder's config). Default: the default config vs the MLP
baseline. Writes OUT/learning.csv (every run's curve), OUT/learning_runs.csv and OUT/learning.md (per run:
mean return at each `--at` step count and env steps to first reach `--threshold`, never-reaching runs marked
as such) and OUT/learning.png (every seed, the mean, and a 95% t-band from 3 seeds on), and prints the table.
"""

from __future__ import annotations

import argparse
import glob
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.ablation.run import RunJob, run_dir_for, train_one  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.io import atomic_write_text  # noqa: E402


def parse_setting(text: str) -> tuple[str, Path, list[str]]:
    label, _, rest = text.partition("=")
    path, _, sets = rest.partition(":")
    return label, Path(path), [s for s in sets.split(",") if s]


def train_settings(settings: list[str], seeds: int, budget: int, out: Path, jobs: int) -> dict[str, list[Path]]:
    runs: dict[str, list] = {}
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for label, path, sets in map(parse_setting, settings):
            futures = []
            for seed in range(seeds):
                config = load_config(path, sets + [f"run.seed={seed}", f"brain.seed={seed}", "run.progress=false"])
                config.run.iterations = math.ceil(budget / (config.env.num_envs * config.ppo.num_steps_per_env))
                job = RunJob(label, seed, run_dir_for(out.resolve(), label, seed), config)
                futures.append((job, pool.submit(train_one, job, lambda: False, str(REPO))))
            runs[label] = [(job, future) for job, future in futures]
        return {label: [job.run_dir for job, f in pairs if f.result().status in ("trained", "reused")]
                for label, pairs in runs.items()}


def per_run(label: str, run_dir: Path, at: list[int], threshold: float) -> dict:
    data = pd.read_csv(run_dir / "metrics.csv")
    seed = int(load_config(run_dir / "config.yaml").run.seed)
    row = {"setting": label, "seed": seed, "run": str(run_dir), "env_steps": int(data["env_steps"].iloc[-1])}
    for steps in at:
        reached = data[data["env_steps"] >= steps]
        row[f"return_at_{steps}"] = float(reached["mean_return"].iloc[0]) if len(reached) else math.nan
    hit = data[data["mean_return"] >= threshold]
    row[f"steps_to_{threshold:g}"] = int(hit["env_steps"].iloc[0]) if len(hit) else math.nan
    row["best_return"] = float(data["mean_return"].max())
    return row


def to_markdown(table: pd.DataFrame, at: list[int], threshold: float) -> str:
    head = (["setting", "seed"] + [f"return at {s / 1e6:g}M" for s in at] + [f"env steps to {threshold:g}", "best"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in table.iterrows():
        steps = r[f"steps_to_{threshold:g}"]
        cells = [r["setting"], str(r["seed"])] + [f"{r[f'return_at_{s}']:.1f}" for s in at]
        cells += [f"{int(steps):,}" if not math.isnan(steps) else f"not reached in {r['env_steps']:,}",
                  f"{r['best_return']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Return: mean return of the last 100 training episodes, logged at the first iteration whose env-step "
                 "count reaches the column's figure.")
    return "\n".join(lines) + "\n"


def plot_runs(runs: dict[str, list[Path]], out: Path, threshold: float) -> Path:
    """Every run as a thin line, the mean over seeds as a thick one; a 95% t-band only from 3 seeds on
    (with 2 seeds the t-interval is 12.7 standard errors wide and hides the curves)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from decentral.ablation.stats import mean_ci_band
    from decentral.io import atomic_path

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.axhline(threshold, color="grey", linestyle=":", linewidth=1, label=f"return {threshold:g}")
    for (label, dirs), color in zip(runs.items(), plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        curves = [pd.read_csv(d / "metrics.csv") for d in dirs]
        if not curves:
            continue
        grid = np.linspace(0, min(c["env_steps"].iloc[-1] for c in curves), 200)
        values = np.array([np.interp(grid, c["env_steps"], c["mean_return"], left=np.nan) for c in curves])
        for row in values:
            ax.plot(grid, row, color=color, linewidth=0.7, alpha=0.5)
        ax.plot(grid, values.mean(0), color=color, linewidth=2, label=f"{label}: mean of {len(curves)} seed(s)")
        if len(curves) >= 3:
            ax.fill_between(grid, *mean_ci_band(values), color=color, alpha=0.15)
    ax.set(xlabel="env steps", ylabel="mean return (last 100 training episodes)",
           title="learning: return vs env steps (thin: each seed)")
    ax.legend(fontsize=8)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--budget", type=int, default=1_000_000, help="env steps per run")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=1, help="runs trained in parallel")
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "bench_learning")
    parser.add_argument("--setting", action="append", default=[], metavar="LABEL=CONFIG[:k=v,...]")
    parser.add_argument("--runs", action="append", default=[], metavar="LABEL=GLOB")
    parser.add_argument("--at", type=int, nargs="+", default=[500_000, 1_000_000], help="env steps to report at")
    parser.add_argument("--threshold", type=float, default=250.0)
    args = parser.parse_args()
    if not args.setting and not args.runs:
        args.setting = ["default=configs/default.yaml", "mlp_baseline=configs/mlp_baseline.yaml"]

    runs = train_settings(args.setting, args.seeds, args.budget, args.out, args.jobs) if args.setting else {}
    for text in args.runs:
        label, _, pattern = text.partition("=")
        runs[label] = [Path(p) for p in sorted(glob.glob(pattern)) if (Path(p) / "metrics.csv").is_file()]
    table = pd.DataFrame([per_run(label, d, args.at, args.threshold) for label, dirs in runs.items() for d in dirs])
    curves = pd.concat([pd.read_csv(d / "metrics.csv")[["env_steps", "mean_return"]].assign(setting=label, run=str(d))
                        for label, dirs in runs.items() for d in dirs])
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "learning.csv", curves.to_csv(index=False))
    atomic_write_text(args.out / "learning_runs.csv", table.to_csv(index=False))
    atomic_write_text(args.out / "learning.md", to_markdown(table, args.at, args.threshold))
    plot_runs(runs, args.out / "learning.png", args.threshold)
    print(to_markdown(table, args.at, args.threshold))
    print(f"wrote {args.out}/learning.csv, learning_runs.csv, learning.md and learning.png")


if __name__ == "__main__":
    main()
