"""`decentral robustness`: trained runs on the robustness suite, intact and lesioned, as tables and a figure.

Per run: every case of the suite (`robustness_suite.SUITE`) for `episodes` deterministic episodes (episode i on
terrain seed `SUITE_SEED + i` and the case's body i), then each lesion (`lesions.LESIONS`) that applies to the
run's controller on the lesion cases. One row per episode (`robustness.csv`); per-run results are cached in
`OUT/per_run/` (keyed by the policy's content, `policy_key`, and the cases, lesions and episodes), so a stopped
command continues, new runs add to the same tables, and a copy of a run folder reuses its episodes.

Tables:
- `robustness.md` / `robustness_summary.csv`: per label (the variant: the run folder's parent for `seed_*`
  folders) and case, the mean return over each run's episodes, then the mean over runs with a 95% t-interval,
  and the falls; and per label a row `all`, each run's mean over its cases, then the same over runs;
- `lesions.md` / `lesions.csv`: per label, lesion and case, the paired difference lesioned - intact (same run,
  same episodes), its mean over runs with a 95% t-interval, and paired tests across runs (Wilcoxon signed-rank
  and paired t on the per-run means; scipy);
- `robustness.png`: per family, return against the perturbation's strength, one line per run.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from decentral.evaluation.gait import alternating_of_flat, episode_gait, flat_gait
from decentral.evaluation.lesions import INTACT, lesion_names, lesioned
from decentral.assembly.policy import TrainedPolicy
from decentral.evaluation.robustness_suite import FAMILY_AXIS, FAMILY_NATIVE, SUITE, SUITE_SEED, Case
from decentral.evaluation.rollout import run_episodes
from decentral.io import atomic_write_text
from decentral.statistics import mean_ci

# Bump when a case's bodies or how a body acts change: cached per-run results of another version are not reused.
# 2: friction scales the contact's friction (it scaled the terrain fixture's, so the contact's by its square root);
#    observation noise no longer reaches rewards and traces; stronger pushes.
SUITE_VERSION = 2
GAIT_COLUMNS = ("swing.hip_0", "swing.hip_1", "at_limit.max", "hip_phase", "hip_phase_R", "hip_cross_hz",
                "alternating")
DEFAULT_LESION_CASES = ("native", "iid", "ood")  # also the CLI's default (decentral/commands/robustness.py)


@dataclass(frozen=True)
class RunTarget:
    """One thing to evaluate: a label (variant), a seed, where it came from, and how to load its policy."""

    label: str
    seed: int | None
    source: str
    load: Callable[[], TrainedPolicy]
    cache_key: str


def label_of(run_dir: Path) -> str:
    """A run's variant label: the parent folder's name for `seed_<n>` folders (ablate / learning layouts)."""
    return run_dir.parent.name if re.fullmatch(r"seed_\d+", run_dir.name) else run_dir.name


def policy_key(payload: dict) -> str:
    """What a checkpoint's policy is, by content: its actor weights, controller spec, config and schedule phase.

    Not the file's path or time, so a copied, cloned or stripped run folder (`--keep-runs`) reuses the episodes
    cached for the same policy, and another checkout of the shipped controller does too."""
    digest = hashlib.sha256()
    for name, tensor in sorted(payload["algorithm"]["actor_state_dict"].items()):
        digest.update(name.encode())
        digest.update(str(tuple(tensor.shape)).encode())
        digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    digest.update(json.dumps([payload.get("config"), payload.get("controller_spec"), payload.get("phase")],
                             sort_keys=True, default=str).encode())
    return digest.hexdigest()[:32]


def episode_rows(policy: TrainedPolicy, target: RunTarget, lesion: str, cases: list[Case], episodes: int,
                 workers: int = 1) -> list[dict]:
    """Every case's `episodes` episodes in one batched evaluation (episode i of a case: terrain seed
    `SUITE_SEED + i`, the case's body i): the batch mixes bodies, so the suite's ~40 cases are a few ticks of
    100 walkers rather than ~40 small batches (the episodes are the same either way: run_episodes' bodies)."""
    pairs = [(case, i) for case in cases for i in range(episodes)]
    bodies = [case.body(i) for case, i in pairs]
    traces = run_episodes(policy, [SUITE_SEED + i for _, i in pairs], bodies=bodies, workers=workers)
    rows = []
    for (case, i), body, episode in zip(pairs, bodies, traces):
        gait = flat_gait(episode_gait(episode.joint_angles, episode.contacts))
        rows.append({"label": target.label, "seed": target.seed, "run": target.source, "lesion": lesion,
                     "case": case.name, "family": case.family, "strength": case.strength, "episode": i,
                     "episode_seed": SUITE_SEED + i, "return": round(episode.native_return, 4),
                     "fell": bool(episode.fell), "distance": round(episode.distance, 4), "length": episode.length,
                     **{f"gait.{name}": gait[name] for name in GAIT_COLUMNS},
                     "body": json.dumps(body.as_dict(), sort_keys=True)})
    return rows


CACHE_COLUMNS = ("lesion", "case", "episode", "return", "fell", "distance", "length")


def read_cached_table(path: Path, cases: list[str], lesion_cases: list[str], episodes: int) -> pd.DataFrame:
    """A cached table of `evaluate_target`, checked: an empty, foreign or cut file in `OUT/per_run/` is a one-line
    error naming it, not a traceback (or a table that counts wrong)."""
    from decentral.errors import UserError

    fix = "remove it (it is re-made) or pass another --out"
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError, UnicodeDecodeError) as error:
        raise UserError(f"robustness cache {path} cannot be read ({type(error).__name__}); {fix}") from None
    missing = [column for column in CACHE_COLUMNS if column not in table.columns]
    if missing:
        raise UserError(f"robustness cache {path} is not a table of this command (no column {missing[0]}); {fix}")
    intact = table[table.lesion == INTACT]
    if sorted(set(intact.case)) != sorted(set(cases)) or len(intact) != len(cases) * episodes:
        raise UserError(f"robustness cache {path} does not hold {episodes} intact episodes of each asked case; {fix}")
    return table


def evaluate_target(target: RunTarget, cases: list[str], lesions: list[str] | None, lesion_cases: list[str],
                    episodes: int, cache_dir: Path, progress: Callable[[str], None] = print,
                    workers: int = 1) -> pd.DataFrame:
    """Every episode of one run (intact on `cases`, each lesion on `lesion_cases`); cached in `cache_dir`.

    `lesions` None: every lesion that applies to the run's controller; a list: those (one that does not apply
    is a UserError from the lesion)."""
    key = hashlib.sha256(json.dumps([SUITE_VERSION, target.cache_key, cases, lesions, lesion_cases, episodes]
                                    ).encode()).hexdigest()[:16]
    cached = cache_dir / f"{re.sub(r'[^A-Za-z0-9_.-]', '_', target.label)}_seed{target.seed}_{key}.csv"
    if not cached.exists():  # the same policy evaluated under another label (a copied run folder)
        cached = next(iter(sorted(cache_dir.glob(f"*_{key}.csv"))), cached) if cache_dir.is_dir() else cached
    if cached.exists():
        table = read_cached_table(cached, cases, lesion_cases, episodes)
        table["label"], table["run"] = target.label, target.source  # as asked now (the folder may have moved)
        gait = table.rename(columns=lambda c: c.removeprefix("gait."))  # judged by the current criteria
        table["gait.alternating"] = [float(alternating_of_flat(row)) for _, row in gait.iterrows()]
        progress(f"{target.label} seed {target.seed} ({target.source}): reused {len(table)} episodes ({cached.name})")
        return table
    started = time.perf_counter()
    policy = target.load()
    names = lesion_names(policy) if lesions is None else list(lesions)
    rows = []
    for lesion in [INTACT, *names]:
        with lesioned(policy, lesion):
            chosen = cases if lesion == INTACT else lesion_cases
            rows += episode_rows(policy, target, lesion, [SUITE[name] for name in chosen], episodes, workers)
    table = pd.DataFrame(rows)
    cache_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(cached, table.to_csv(index=False))
    intact = table[table.lesion == INTACT].groupby("case")["return"].mean()
    shown = ", ".join(f"{c} {intact[c]:.1f}" for c in ("native", "iid", "ood") if c in intact)
    checkpoint = f"{Path(policy.checkpoint).name} of iteration {policy.iteration}" if policy.checkpoint else "checkpoint"
    progress(f"{target.label} seed {target.seed} ({target.source}, {checkpoint}): "
             f"{len(table)} episodes in {time.perf_counter() - started:.0f} s; {shown}"
             + (f"; lesions: {', '.join(names)}" if names else "; no lesions apply"))
    return table


#: The summary's row over the whole suite: each run's mean over its cases, then the mean over runs.
ALL_CASES = "all"


def run_case_means(table: pd.DataFrame) -> pd.DataFrame:
    """Per label, run and case (intact episodes): mean return `ret`, falls, episodes, alternating fraction; plus per
    label and run a row of case `ALL_CASES`: the mean over its case means (every case weighs the same)."""
    intact = table[table.lesion == INTACT]
    per_run = intact.groupby(["label", "run", "case"], sort=False).agg(
        ret=("return", "mean"), falls=("fell", "sum"), episodes=("fell", "size"),
        alternating=("gait.alternating", "mean")).reset_index()
    whole_suite = per_run.groupby(["label", "run"], sort=False).agg(
        ret=("ret", "mean"), falls=("falls", "sum"), episodes=("episodes", "sum"),
        alternating=("alternating", "mean")).reset_index().assign(case=ALL_CASES)
    return pd.concat([per_run, whole_suite], ignore_index=True)


def summary_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per label and case (intact): mean return per run, then mean over runs [95% t-CI], falls, gait means; and
    per label a row `ALL_CASES`: each run's mean over its case means (every case weighs the same), then the same."""
    rows = []
    for (label, case), group in run_case_means(table).groupby(["label", "case"], sort=False):
        interval = mean_ci(group.ret.to_numpy())  # the 95% Student-t interval of every table
        mean, low, high = interval.mean, interval.low, interval.high
        rows.append({"label": label, "case": case, "runs": len(group), "mean_return": mean, "ci_low": low,
                     "ci_high": high, "falls": int(group.falls.sum()), "episodes": int(group.episodes.sum()),
                     "alternating_fraction": float(group.alternating.mean())})
    return pd.DataFrame(rows)


def lesion_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per label, lesion and case: paired differences lesioned - intact over the same episodes of the same run."""
    from scipy import stats

    keys = ["label", "run", "case", "episode"]
    intact = table[table.lesion == INTACT].set_index(keys)["return"]
    rows = []
    for (label, lesion, case), group in table[table.lesion != INTACT].groupby(["label", "lesion", "case"], sort=False):
        paired = group.set_index(keys)["return"]
        difference = (paired - intact.reindex(paired.index)).dropna()
        per_run = difference.groupby(level="run").mean()
        interval = mean_ci(per_run.to_numpy())
        mean, low, high = interval.mean, interval.low, interval.high
        n = len(per_run)
        wilcoxon = float(stats.wilcoxon(per_run.to_numpy()).pvalue) if n >= 2 and per_run.abs().sum() > 0 else math.nan
        paired_t = float(stats.ttest_1samp(per_run.to_numpy(), 0.0).pvalue) if n >= 2 else math.nan
        falls = int(group.fell.sum())
        rows.append({"label": label, "lesion": lesion, "case": case, "runs": n,
                     "intact_return": float(intact.reindex(paired.index).groupby(level="run").mean().mean()),
                     "lesioned_return": float(paired.groupby(level="run").mean().mean()),
                     "mean_difference": mean, "ci_low": low, "ci_high": high,
                     "wilcoxon_p": wilcoxon, "paired_t_p": paired_t, "lesioned_falls": falls,
                     "episodes": int(len(group))})
    return pd.DataFrame(rows)


def _fmt(value: float, digits: int = 1) -> str:
    return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.{digits}f}"


def summary_markdown(summary: pd.DataFrame) -> str:
    labels = list(dict.fromkeys(summary.label))
    cases = list(dict.fromkeys(summary.case))
    lines = ["Mean return per case: each run's mean over its episodes, then the mean over runs [95% t-interval "
             f"over runs]; falls / episodes. Row `{ALL_CASES}`: each run's mean over its cases (every case weighs "
             "the same), then the mean over runs.", "",
             "| case | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    cell = {(r.label, r.case): r for r in summary.itertuples()}
    for case in cases:
        parts = []
        for label in labels:
            r = cell.get((label, case))
            if r is None:
                parts.append("")
                continue
            interval = f" [{_fmt(r.ci_low)}, {_fmt(r.ci_high)}]" if r.runs >= 2 else ""
            parts.append(f"{_fmt(r.mean_return)}{interval} ({r.falls}/{r.episodes} {'fall' if r.falls == 1 else 'falls'}, n={r.runs})")
        lines.append(f"| {case} | " + " | ".join(parts) + " |")
    return "\n".join(lines) + "\n"


def lesion_markdown(lesions: pd.DataFrame) -> str:
    if lesions.empty:
        return "No lesions were evaluated (no run has a controller they apply to).\n"
    lines = ["Lesioned minus intact return, paired (same run, same episodes and bodies): mean over runs of each "
             "run's mean difference [95% t-interval]; p-values across runs (Wilcoxon signed-rank, paired t; n/a "
             "below 2 runs).", "",
             "| label | lesion | case | runs | intact | lesioned | difference [95% CI] | Wilcoxon p | paired t p "
             "| lesioned falls |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in lesions.itertuples():
        lines.append(f"| {r.label} | {r.lesion} | {r.case} | {r.runs} | {_fmt(r.intact_return)} | "
                     f"{_fmt(r.lesioned_return)} | {_fmt(r.mean_difference)} [{_fmt(r.ci_low)}, {_fmt(r.ci_high)}] | "
                     f"{_fmt(r.wilcoxon_p, 3)} | {_fmt(r.paired_t_p, 3)} | {r.lesioned_falls}/{r.episodes} |")
    return "\n".join(lines) + "\n"


def plot_families(table: pd.DataFrame, path: Path) -> Path | None:
    """Return vs strength per family, one line per run (colour per label), the native case as each family's origin."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from decentral.io import save_png

    intact = table[table.lesion == INTACT]
    families = [f for f in FAMILY_AXIS if f in set(intact.family)]
    if not families:
        return None
    per_run = intact.groupby(["label", "run", "case", "family", "strength"], dropna=False)["return"].mean().reset_index()
    native = intact[intact.case == "native"].groupby(["label", "run"])["return"].mean()
    labels = list(dict.fromkeys(intact.label))
    colours = {label: plt.cm.tab10(i % 10) for i, label in enumerate(labels)}
    fig, axes = plt.subplots(1, len(families), figsize=(3.6 * len(families), 3.4), squeeze=False)
    for ax, family in zip(axes[0], families):
        rows = per_run[per_run.family == family]
        for (label, run), group in rows.groupby(["label", "run"], sort=False):
            x, y = group.strength.to_list(), group["return"].to_list()
            if (label, run) in native.index:
                x, y = [FAMILY_NATIVE[family], *x], [float(native[(label, run)]), *y]
            order = np.argsort(x)
            ax.plot(np.array(x)[order], np.array(y)[order], "o-", color=colours[label], alpha=0.7, lw=1, ms=3,
                    label=label)
        ax.set_title(family)
        ax.set_xlabel(FAMILY_AXIS[family])
        ax.axhline(0, color="grey", lw=0.5)
        if family in ("weak_knee", "short_leg", "low_friction"):
            ax.invert_xaxis()  # stronger perturbation to the right
    axes[0][0].set_ylabel("return (mean over episodes)")
    handles, names = axes[0][0].get_legend_handles_labels()
    unique = dict(zip(names, handles))
    fig.legend(unique.values(), unique.keys(), loc="upper center", ncol=min(len(unique), 6), fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    return save_png(fig, path, bbox_inches=None)


def write_outputs(table: pd.DataFrame, out: Path) -> dict[str, Path]:
    """robustness.csv, robustness_summary.csv, robustness.md, lesions.csv, lesions.md, robustness.png in `out`."""
    out.mkdir(parents=True, exist_ok=True)
    summary, lesions = summary_table(table), lesion_table(table)
    paths = {"episodes": out / "robustness.csv", "summary_csv": out / "robustness_summary.csv",
             "summary": out / "robustness.md", "lesions_csv": out / "lesions.csv", "lesions": out / "lesions.md"}
    atomic_write_text(paths["episodes"], table.to_csv(index=False))
    atomic_write_text(paths["summary_csv"], summary.to_csv(index=False))
    atomic_write_text(paths["summary"], summary_markdown(summary))
    atomic_write_text(paths["lesions_csv"], lesions.to_csv(index=False))
    atomic_write_text(paths["lesions"], lesion_markdown(lesions))
    figure = plot_families(table, out / "robustness.png")
    if figure is not None:
        paths["figure"] = figure
    return paths
