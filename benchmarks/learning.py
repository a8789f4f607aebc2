"""Learning benchmark: return vs env steps of several settings, per seed, at a fixed budget.

    python benchmarks/learning.py --budget 1000000 --seeds 2 --jobs 2 --out runs/bench_learning \
        --setting default=configs/default.yaml --setting "chunk0=configs/default.yaml:ppo.bptt_chunk_length=0"
    python benchmarks/learning.py --budget 1000000 --out benchmarks/results/bptt \
        --runs "chunk 8 (default)=runs/ablation_coordination/full/seed_*" --runs "chunk 0=runs/bench_bptt/chunk0/seed_*"

Besides the training mean (stochastic policy, last 100 episodes) every run reports its evaluations during training
(`run.eval_interval`: deterministic episodes on the same seeds for every run; the best of them is `best.pt`, an
optimistic pick) and, with `--fresh-episodes N` (default 100, the standard evaluation), a fresh deterministic evaluation of `best.pt` and
of the final checkpoint on other seeds (`--fresh-seed`, default the standard evaluation's 7,000,000 + i), with falls and the gait
measures (`decentral.evaluation.gait`); those results are kept in each run folder's `fresh_eval/` and reused.

`--setting LABEL=CONFIG[:key=value,key=value]` trains (variant LABEL, seed s) as an ordinary `decentral train`
run under OUT/LABEL/seed_<s>/ with run.seed = brain.seed = s, the same seeds for every setting (finished runs
are reused, interrupted ones resume: the ablation machinery). `--runs LABEL=GLOB` adds finished run folders as
they are (no training; the seed is read from each folder's config; a kept run's `metrics.csv.gz` is read like a
`metrics.csv`). Each label is given once: a repeated label, or a glob that matches no run folder, is a one-line
error (one glob covers several folders: `seed_[01]`, `seed_*`). Default: the default config vs the MLP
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

import json

import pandas as pd

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from decentral.ablation.run import RunJob, run_dir_for, train_one  # noqa: E402
from decentral.config import load_config  # noqa: E402
from decentral.config.seed_blocks import STANDARD_EPISODES, STANDARD_SEED  # noqa: E402
from decentral.errors import UserError  # noqa: E402
from decentral.evaluation.training_evaluations import evaluation_figures, metrics_file, read_metrics  # noqa: E402
from decentral.io import atomic_write_text, check_writable_folder  # noqa: E402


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


#: Issue 21's goal: best.pt's fresh evaluation alternates and returns at least this much.
GOAL_RETURN = 280.0

#: The standard evaluation's figures (`decentral.evaluation.standard`) kept with each fresh evaluation.
STANDARD_FIGURES = ("return_ci95", "fall_rate", "fall_rate_ci95", "share_300", "solved")
#: The figures of a fresh evaluation that the tables read (a cached evaluation lacking one is made again).
FRESH_FIGURES = ("iteration", "mean_return", "std_return", "falls", "mean_distance", "alternating",
                 "alternating_episodes", "swing.hip_0", "swing.hip_1", "hip_phase", "hip_phase_R", "at_limit.max",
                 "hip_cross_hz", "hip_offset", "episodes", "seed", *STANDARD_FIGURES)


def fresh_evaluation(run_dir: Path, which: str, episodes: int, seed: int) -> dict:
    """`decentral evaluate`'s figures of `which` (best / latest) on seeds seed..seed+episodes-1, cached in
    RUN/fresh_eval/ (keyed by the checkpoint's iteration, the seeds and the gait criteria's version)."""
    from decentral.evaluation.gait import GAIT_CRITERIA_VERSION, flat_gait, is_alternating
    from decentral.assembly.policy import load_trained_policy
    from decentral.evaluation.rollout import default_workers, run_episodes, summarise

    policy = load_trained_policy(run_dir, which)
    cache = run_dir / "fresh_eval" / (f"{policy.checkpoint.stem}_{policy.iteration}_{seed}_{episodes}"
                                      f"_gait{GAIT_CRITERIA_VERSION}.json")  # older criteria: evaluated again
    if cache.is_file():
        cached = json.loads(cache.read_text())
        if set(FRESH_FIGURES) <= set(cached):  # an older cache lacks the measures added since: evaluated again
            return cached
    summary = summarise(run_episodes(policy, [seed + i for i in range(episodes)],
                                     workers=default_workers(episodes)))
    result = {"checkpoint": policy.checkpoint.name, "iteration": policy.iteration, "seed": seed,
              "episodes": episodes, "mean_return": summary["mean_return"], "std_return": summary["std_return"],
              "falls": summary["falls"], "mean_distance": summary["mean_distance"],
              **{k: summary[k] for k in STANDARD_FIGURES},
              "alternating_episodes": summary["gait"]["alternating_episodes"],
              "alternating": is_alternating(summary["gait"])["alternating"], **flat_gait(summary["gait"])}
    cache.parent.mkdir(exist_ok=True)
    atomic_write_text(cache, json.dumps(result, indent=2) + "\n")
    return result


def per_run(label: str, run_dir: Path, at: list[int], threshold: float, fresh_episodes: int = 0,
            fresh_seed: int = STANDARD_SEED, fresh_checkpoints: tuple[str, ...] = ("best", "latest")) -> dict:
    data = read_metrics(run_dir)  # metrics.csv, or metrics.csv.gz of a kept run folder
    config = load_config(run_dir / "config.yaml")
    row = {"setting": label, "seed": int(config.run.seed), "run": str(run_dir),
           "env_steps": int(data["env_steps"].iloc[-1])}
    for steps in at:
        reached = data[data["env_steps"] >= steps]
        row[f"return_at_{steps}"] = float(reached["mean_return"].iloc[0]) if len(reached) else math.nan
    hit = data[data["mean_return"] >= threshold]
    row[f"steps_to_{threshold:g}"] = int(hit["env_steps"].iloc[0]) if len(hit) else math.nan
    row["best_return"] = float(data["mean_return"].max())
    row.update(evaluation_figures(data, threshold))
    if fresh_episodes:
        for which in fresh_checkpoints:
            if which == "best" and not (run_dir / "checkpoints" / "best.pt").is_file():
                continue  # trained without evaluations: no best.pt to evaluate (evaluate would use the latest)
            fresh = fresh_evaluation(run_dir, which, fresh_episodes, fresh_seed)
            row.update({f"fresh_{which}.{key}": fresh[key] for key in FRESH_FIGURES})
    return row


def _cell(value: float, digits: int = 1) -> str:
    return "n/a" if value != value else f"{value:,.{digits}f}"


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
    lines.append("Return: mean return of the last 100 training episodes (stochastic policy), logged at the first "
                 "iteration whose env-step count reaches the column's figure.")
    if "best_eval_return" in table and table["best_eval_return"].notna().any():
        lines += ["", evaluation_markdown(table, threshold)]
    return "\n".join(lines) + "\n"


def _standard_cell(r, prefix: str) -> str:
    """`268.6 [250.1, 287.0] (4/100 [1.6, 9.8]%); no`: a fresh evaluation's standard figures ("not run" where
    `--fresh-checkpoints` left it out)."""
    if r.get(f"{prefix}.mean_return") is None or r.get(f"{prefix}.mean_return") != r.get(f"{prefix}.mean_return"):
        return "not run"
    low, high = r[f"{prefix}.return_ci95"] if isinstance(r.get(f"{prefix}.return_ci95"), list) else (math.nan,) * 2
    fall_low, fall_high = (r[f"{prefix}.fall_rate_ci95"] if isinstance(r.get(f"{prefix}.fall_rate_ci95"), list)
                           else (math.nan,) * 2)
    solved = "yes" if r.get(f"{prefix}.solved") else "no"
    return (f"{_cell(r[f'{prefix}.mean_return'])} [{_cell(low)}, {_cell(high)}] "
            f"({int(r[f'{prefix}.falls'])}/{int(r[f'{prefix}.episodes'])} [{_cell(100 * fall_low)}, "
            f"{_cell(100 * fall_high)}]%); {solved}")


def evaluation_markdown(table: pd.DataFrame, threshold: float) -> str:
    """Per run: the evaluations during training and (if run) the fresh evaluations of best.pt and the end."""
    fresh = "fresh_best.mean_return" in table
    head = ["setting", "seed", "best.pt: evaluation return (iteration)", "end: evaluation return",
            f"env steps to an evaluation >= {threshold:g}"]
    if fresh:
        head += ["best.pt, fresh: return [95% t] (falls [95% Wilson]); solved",
                 "end, fresh: return [95% t] (falls [95% Wilson]); solved",
                 "best.pt, fresh: hip swings / phase (R) / at limit / hips pass (Hz) / hip_0 - hip_1",
                 "best.pt, fresh: alternating (episodes)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in table.iterrows():
        if r["best_eval_return"] != r["best_eval_return"]:  # trained without evaluations (run.eval_interval 0)
            lines.append("| " + " | ".join([r["setting"], str(r["seed"])] + ["n/a"] * (len(head) - 2)) + " |")
            continue
        reached = (f"{int(r['eval_steps_to_threshold']):,}" if r["eval_reached"] else
                   f"not reached in {int(r['final_eval_steps']):,}")
        cells = [r["setting"], str(r["seed"]), f"{_cell(r['best_eval_return'])} ({int(r['best_eval_steps']):,} steps)",
                 _cell(r["final_eval_return"]), reached]
        if fresh:
            for which in ("best", "latest"):
                cells.append(_standard_cell(r, f"fresh_{which}"))
            cells.append(f"{_cell(r['fresh_best.swing.hip_0'], 2)}, {_cell(r['fresh_best.swing.hip_1'], 2)} rad / "
                         f"{_cell(r['fresh_best.hip_phase'], 2)} ({_cell(r['fresh_best.hip_phase_R'], 2)}) / "
                         f"{_cell(r['fresh_best.at_limit.max'], 2)} / {_cell(r.get('fresh_best.hip_cross_hz', math.nan), 2)}"
                         f" / {_cell(r.get('fresh_best.hip_offset', math.nan), 2)} rad")
            cells.append(f"{'yes' if r['fresh_best.alternating'] else 'no'} "
                         f"({int(r['fresh_best.alternating_episodes'])}/{int(r['fresh_best.episodes'])})")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    text = ("Evaluation during training: deterministic episodes every run.eval_interval iterations and at the end, "
            "on the same seeds for every run (run.eval_seed + i); best.pt is the best of them, picked on those "
            "seeds, so its figure there is optimistic.")
    if fresh:
        r = table.iloc[0]
        text += (f" Fresh: {int(r['fresh_best.episodes'])} deterministic episodes on other seeds "
                 f"({int(r['fresh_best.seed'])} + i; 7,000,000 + i is the standard evaluation's held-out block), the "
                 "mean return [95% Student-t interval over episodes] (falls/episodes [95% Wilson interval of the fall "
                 "rate]); solved: a mean >= 300 over >= 100 episodes (Gymnasium's reward_threshold); gait on those episodes: "
                 "5-95% swing range of each hip, hip-hip phase difference (circular mean, rad; pi = alternating) "
                 "and its resultant R, the largest fraction of steps any joint spends within 0.05 rad of a limit, "
                 "how often per second the hips pass each other, and the mean of hip_0 - hip_1 (the gap between the "
                 "hips' mean angles); alternating: the summary meets issue 21's "
                 "criteria (both hips swing >= 0.5 rad, phase within pi +- pi/4 with R >= 0.6, no joint at a limit "
                 "> 20% of steps, the hips pass each other >= 0.5 times per second), and in how many episodes "
                 "alone.")
    lines.append(text)
    return "\n".join(lines)


def summary_markdown(table: pd.DataFrame, threshold: float) -> str:
    """Per setting: mean [95% t-interval] over seeds of the evaluation figures, and the runs reaching threshold."""
    from decentral.statistics import mean_ci

    columns = [("best_eval_return", "best.pt, evaluation during training"),
               ("fresh_best.mean_return", "best.pt, fresh evaluation"),
               ("fresh_latest.mean_return", "end, fresh evaluation"),
               ("final_return", "training mean at the end")]
    if "fresh_best.mean_return" in table:  # how optimistic the choice of best.pt is, run by run
        table = table.assign(selection_optimism=table["best_eval_return"] - table["fresh_best.mean_return"])
        columns.insert(2, ("selection_optimism", "selection optimism: best.pt during training - fresh"))
    columns = [(c, label) for c, label in columns if c in table]
    head = ["setting", "seeds"] + [label for _, label in columns] + [f"runs with a best.pt evaluation >= {threshold:g}",
                                                                    "falls (fresh, best.pt / end)",
                                                                    "solved (fresh, best.pt / end)",
                                                                    f"goal: best.pt alternates, fresh return >= {GOAL_RETURN:g}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for setting, group in table.groupby("setting", sort=False):
        cells = [setting, str(len(group))]
        for column, _ in columns:
            ci = mean_ci(group[column])
            cells.append(f"{_cell(ci.mean)} [{_cell(ci.low)}, {_cell(ci.high)}]" if ci.low == ci.low
                         else _cell(ci.mean))
        cells.append(f"{int((group['best_eval_return'] >= threshold).sum())}/{len(group)}")
        if "fresh_best.falls" in group:
            episodes = int(group["fresh_best.episodes"].sum())
            latest = (f"{int(group['fresh_latest.falls'].sum())}/{episodes}" if "fresh_latest.falls" in group
                      else "not run")
            cells.append(f"{int(group['fresh_best.falls'].sum())}/{episodes} / {latest}")
            solved = [f"{int(group[f'fresh_{w}.solved'].fillna(False).astype(bool).sum())}/{len(group)}"
                      if f"fresh_{w}.solved" in group else "not run" for w in ("best", "latest")]
            cells.append(f"{solved[0]} / {solved[1]}")
            goal = group["fresh_best.alternating"].astype(bool) & (group["fresh_best.mean_return"] >= GOAL_RETURN)
            cells.append(f"{int(goal.sum())}/{len(group)}")
        else:
            cells += ["n/a", "n/a", "n/a"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Mean over seeds [95% Student-t interval]. Selection optimism: each run's best.pt figure during "
              "training (the evaluation it was picked on) minus its fresh evaluation. Goal (issue 21): the fresh evaluation of best.pt "
              f"alternates (the criteria below) and returns >= {GOAL_RETURN:g}; the goal asks for 3 of 5 seeds."]
    return "\n".join(lines) + "\n"


def plot_runs(runs: dict[str, list[Path]], out: Path, threshold: float) -> Path:
    """Every run as a thin line, the mean over seeds as a thick one; a 95% t-band only from 3 seeds on
    (with 2 seeds the t-interval is 12.7 standard errors wide and hides the curves)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from decentral.statistics import mean_ci_band
    from decentral.io import save_png

    all_curves = {label: [read_metrics(d) for d in dirs] for label, dirs in runs.items()}
    evaluated = any("eval_return" in c and c["eval_return"].notna().any() for cs in all_curves.values() for c in cs)
    fig, axes = plt.subplots(1, 2 if evaluated else 1, figsize=(14 if evaluated else 8, 4.5), squeeze=False)
    ax = axes[0, 0]
    ax.axhline(threshold, color="grey", linestyle=":", linewidth=1, label=f"return {threshold:g}")
    for (label, curves), color in zip(all_curves.items(), plt.rcParams["axes.prop_cycle"].by_key()["color"]):
        if not curves:
            continue
        grid = np.linspace(0, min(c["env_steps"].iloc[-1] for c in curves), 200)
        values = np.array([np.interp(grid, c["env_steps"], c["mean_return"], left=np.nan) for c in curves])
        for row in values:
            ax.plot(grid, row, color=color, linewidth=0.7, alpha=0.5)
        ax.plot(grid, values.mean(0), color=color, linewidth=2, label=f"{label}: mean of {len(curves)} seed(s)")
        if len(curves) >= 3:
            ax.fill_between(grid, *mean_ci_band(values), color=color, alpha=0.15)
        if evaluated:  # each run's evaluations during training: the fragile deterministic policy, seed by seed
            right = axes[0, 1]
            for i, c in enumerate(curves):
                points = c[c["eval_return"].notna()] if "eval_return" in c else c.iloc[:0]
                right.plot(points["env_steps"], points["eval_return"], color=color, marker="o", markersize=3,
                           linewidth=0.8, alpha=0.8, label=f"{label}" if i == 0 else None)
                if len(points):
                    best = points.loc[points["eval_return"].idxmax()]
                    right.plot(best["env_steps"], best["eval_return"], color=color, marker="*", markersize=11)
    ax.set(xlabel="env steps", ylabel="mean return (last 100 training episodes)",
           title="training return vs env steps (thin: each seed)")
    ax.legend(fontsize=8)
    if evaluated:
        right = axes[0, 1]
        right.axhline(threshold, color="grey", linestyle=":", linewidth=1)
        right.set(xlabel="env steps", ylabel="evaluation return (deterministic)",
                  title="evaluations during training, each seed (star: best.pt)")
        right.legend(fontsize=8)
    return save_png(fig, out)


def finished_runs(texts: list[str], taken: set[str] = frozenset()) -> dict[str, list[Path]]:
    """`--runs LABEL=GLOB` -> {LABEL: the run folders GLOB matches, sorted}: a folder counts when it holds a
    training curve (`metrics.csv`, or a kept run's `metrics.csv.gz`). A label is one glob: given twice (or also a
    `--setting`'s label, in `taken`) it is a one-line error, as is a glob that matches no run folder."""
    runs: dict[str, list[Path]] = {}
    for text in texts:
        label, equals, pattern = text.partition("=")
        if not equals or not label or not pattern:
            raise UserError(f"--runs {text!r}: expected LABEL=GLOB (e.g. \"full=runs/ablation/full/seed_*\")")
        if label in runs or label in taken:
            raise UserError(f"--runs label {label!r} is given twice; give each label one glob (a glob may match "
                            f"several folders: [01], *), or another label for the other folders")
        matches = sorted(glob.glob(pattern))
        runs[label] = [Path(p) for p in matches if metrics_file(p) is not None]
        if not runs[label]:
            found = (f"matches {len(matches)} path(s), none a run folder with metrics.csv" if matches
                     else "matches nothing")
            raise UserError(f"--runs {label}={pattern}: the pattern {found}")
    return runs


def check_arguments(args: argparse.Namespace) -> None:
    """Before anything is trained, read or written: the numbers are in range and the output folders can be made."""
    for name, low in (("budget", 1), ("seeds", 1), ("jobs", 1), ("fresh_episodes", 0), ("fresh_seed", 0)):
        if getattr(args, name) < low:
            raise UserError(f"--{name.replace('_', '-')} must be >= {low}, got {getattr(args, name)}")
    if len({label for label, _, _ in map(parse_setting, args.setting)}) < len(args.setting):
        raise UserError("--setting labels must differ (each names its own folder OUT/LABEL)")
    check_writable_folder(args.out, "--out", "pass a folder (the tables and the figure are written into it)")
    if args.keep_runs is not None:
        check_writable_folder(args.keep_runs, "--keep-runs folder")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--budget", type=int, default=1_000_000, help="env steps per run")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--jobs", type=int, default=1, help="runs trained in parallel")
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "bench_learning")
    parser.add_argument("--setting", action="append", default=[], metavar="LABEL=CONFIG[:k=v,...]")
    parser.add_argument("--runs", action="append", default=[], metavar="LABEL=GLOB",
                        help="finished run folders (each label once; a glob matching no run folder is an error)")
    parser.add_argument("--at", type=int, nargs="+", default=[500_000, 1_000_000], help="env steps to report at")
    parser.add_argument("--threshold", type=float, default=250.0)
    parser.add_argument("--fresh-episodes", type=int, default=STANDARD_EPISODES,
                        help="fresh deterministic episodes of best.pt and the final checkpoint per run (0: none)")
    parser.add_argument("--fresh-seed", type=int, default=STANDARD_SEED,
                        help="seed of the first fresh episode (default: the standard evaluation's held-out block)")
    parser.add_argument("--fresh-checkpoints", nargs="+", choices=("best", "latest"), default=["best", "latest"],
                        help="which checkpoints get the fresh evaluation (default both; best alone halves the time)")
    parser.add_argument("--keep-runs", type=Path, default=None, metavar="DIR",
                        help="also keep every run as a stripped run folder DIR/LABEL/seed_S (config, metrics, best.pt "
                             "and the final checkpoint without optimiser or critic, fresh evaluations): the study's "
                             "tables can be re-made from them with --runs")
    args = parser.parse_args(argv)
    if not args.setting and not args.runs:
        args.setting = ["default=configs/default.yaml", "mlp_baseline=configs/mlp_baseline.yaml"]
    check_arguments(args)
    given = finished_runs(args.runs, {label for label, _, _ in map(parse_setting, args.setting)})
    for label, dirs in given.items():  # before any training: every given run folder's curve is readable
        for d in dirs:
            read_metrics(d)

    runs = train_settings(args.setting, args.seeds, args.budget, args.out, args.jobs) if args.setting else {}
    runs.update(given)
    table = pd.DataFrame([per_run(label, d, args.at, args.threshold, args.fresh_episodes, args.fresh_seed,
                                  tuple(args.fresh_checkpoints))
                          for label, dirs in runs.items() for d in dirs])
    if table.empty:
        raise UserError("no finished runs to report (every --setting's training failed?)")
    curves = pd.concat([read_metrics(d)[["env_steps", "mean_return"]].assign(setting=label, run=str(d))
                        for label, dirs in runs.items() for d in dirs])
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "learning.csv", curves.to_csv(index=False))
    atomic_write_text(args.out / "learning_runs.csv", table.to_csv(index=False))
    if args.keep_runs is not None:
        from decentral.pretrained import keep_run_folders

        keep_run_folders((d, args.keep_runs / label / f"seed_{int(load_config(d / 'config.yaml').run.seed)}")
                         for label, dirs in runs.items() for d in dirs)
    markdown = summary_markdown(table, args.threshold) + "\n" + to_markdown(table, args.at, args.threshold)
    atomic_write_text(args.out / "learning.md", markdown)
    plot_runs(runs, args.out / "learning.png", args.threshold)
    print(markdown)
    print(f"wrote {args.out}/learning.csv, learning_runs.csv, learning.md and learning.png")


if __name__ == "__main__":  # a user error: one line and exit 2, as under `decentral bench`
    from decentral.errors import run_main

    raise SystemExit(run_main("benchmarks/learning.py", main))
