"""Ablation statistics on hand-made inputs with known answers, and the tables built from hand-made runs."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from decentral.ablation.aggregate import RunRef, aggregate
from decentral.ablation.progress import Progress, duration
from decentral.ablation.run import RunResult
from decentral.statistics import compare, mean_ci, permutation_p, seeds_for_power, t_test_power, welch

BASE = np.array([10.0, 12.0, 9.0, 11.0, 13.0])


def test_mean_ci_is_the_student_t_interval():
    interval = mean_ci([1, 2, 3, 4, 5])
    # mean 3, sample std sqrt(2.5), t(0.975, 4) = 2.7764
    half = 2.7764451051977987 * math.sqrt(2.5) / math.sqrt(5)
    assert interval.mean == 3 and interval.low == pytest.approx(3 - half) and interval.high == pytest.approx(3 + half)
    assert math.isnan(mean_ci([7.0]).low) and mean_ci([7.0]).mean == 7.0
    assert mean_ci([1, float("nan"), 3]).n == 2


def test_equal_groups_give_p_near_one():
    difference, low, high, p = welch(BASE, BASE)
    assert difference == 0 and low < 0 < high and p == pytest.approx(1.0)
    assert permutation_p(BASE, BASE) == pytest.approx(1.0)
    # Two groups drawn alike (a reshuffle of the same values): nothing to detect.
    assert welch(BASE[::-1], BASE)[3] == pytest.approx(1.0)
    assert math.isinf(seeds_for_power(BASE, BASE))


def test_shifted_groups_give_p_small_and_the_right_interval():
    shifted = BASE + 20
    difference, low, high, p = welch(shifted, BASE)
    assert difference == pytest.approx(20) and low < 20 < high and low > 15
    assert p < 1e-5
    # Exact permutation test of 5 vs 5 completely separated values: 2 of 252 relabellings are as extreme.
    assert permutation_p(shifted, BASE) == pytest.approx(2 / 252)
    assert seeds_for_power(shifted, BASE) == 2


def test_seeds_for_power_matches_the_textbook_sample_sizes():
    # Two-sided two-sample t-test, alpha 0.05, power 0.8: d = 0.5 -> 64, 0.8 -> 26, 1.0 -> 17 per group.
    sd = BASE.std(ddof=1)
    for d, n in ((0.5, 64), (0.8, 26), (1.0, 17)):
        assert seeds_for_power(BASE + d * sd, BASE) == n
        assert t_test_power(d, n) >= 0.8 > t_test_power(d, n - 1)


def test_a_variant_that_never_reaches_the_threshold_is_counted_not_dropped():
    budget = 1_000_000.0
    full = [400_000.0, 520_000.0, 610_000.0, 700_000.0, 650_000.0]
    never = [budget] * 5  # censored at the budget
    result = compare(never, full, test="permutation")
    assert result.difference == pytest.approx(budget - np.mean(full))
    assert result.p_value == pytest.approx(2 / 252)  # every censored run is later than every run of full
    # Both groups never reaching it: nothing tells them apart.
    assert compare(never, never, test="permutation").p_value == 1.0


def write_run(folder, returns, steps_per_iteration=100):
    folder.mkdir(parents=True)
    n = len(returns)
    pd.DataFrame({"iteration": range(n), "env_steps": [steps_per_iteration * (i + 1) for i in range(n)],
                  "mean_return": returns}).to_csv(folder / "metrics.csv", index=False)
    return folder


def test_aggregate_tables_and_the_never_reaching_variant(tmp_path):
    rng = np.random.default_rng(0)
    runs = {"full": [], "never": []}
    for seed in range(5):
        curve = np.linspace(-100, 150, 10) + rng.normal(0, 5, 10)
        curve[0] = np.nan  # no finished episode yet
        runs["full"].append(RunRef("full", seed, write_run(tmp_path / "full" / str(seed), curve), 10))
        flat = np.full(12, -100.0) + rng.normal(0, 5, 12)  # trained longer: cut to 10 iterations
        runs["never"].append(RunRef("never", seed, write_run(tmp_path / "never" / str(seed), flat), 10))
    tables = aggregate(runs, threshold=100.0, out=tmp_path / "out")
    per_run = tables["runs"]
    assert len(per_run) == 10 and per_run.loc[per_run.variant == "never", "reached"].sum() == 0
    assert (per_run.loc[per_run.variant == "never", "steps_to_threshold"] == 1000).all()  # censored at the budget
    variants = tables["variants"].set_index("variant")
    assert variants.loc["never", "reached"] == 0 and variants.loc["full", "reached"] == 5
    comparisons = tables["comparisons"].set_index("figure")
    assert comparisons.loc["final_return", "p_value"] < 1e-4 and comparisons.loc["final_return", "test"] == "welch"
    assert comparisons.loc["steps_to_threshold", "test"] == "permutation"
    assert comparisons.loc["steps_to_threshold", "difference"] > 0
    for name in ("ablation.md", "ablation.csv", "ablation_vs_full.csv", "ablation_runs.csv", "ablation.png"):
        assert (tmp_path / "out" / name).stat().st_size > 100
    md = (tmp_path / "out" / "ablation.md").read_text()
    assert "| never | 5 |" in md and "(0/5)" in md and "95% Student-t" in md and "Welch" in md


def test_progress_counts_runs_and_estimates_the_time_left():
    lines = []
    clock = iter([0.0, 100.0, 200.0, 300.0]).__next__
    progress = Progress(total=4, parallel=2, log=lines.append, clock=clock)
    progress.record(RunResult("full", 0, "reused", 20, final_return=5.0), 10)
    progress.record(RunResult("full", 1, "trained", 10, final_return=-3.25, wall_s=600.0), 10)
    assert lines[0] == "[1/4] full seed 0: final return 5.0 (finished earlier, reused; its first 10 of 20 " \
                       "iterations are used)"
    assert lines[1].startswith("[2/4] full seed 1: final return -3.2 (trained in 10m00s)")
    assert lines[1].endswith("ETA 10m00s")  # 2 left, 2 at once, 600 s each
    progress.record(RunResult("rewired", 0, "failed", 3, wall_s=5.0, message="exit 1: boom"), 10)
    assert "FAILED" in lines[2] and "boom" in lines[2] and lines[2].startswith("[2/4]")
    assert duration(3 * 3600 + 5 * 60) == "3h05m" and duration(float("nan")) == "?"


def test_phase_changes_are_the_env_steps_done_when_a_new_phase_starts():
    from decentral.ablation.aggregate import phase_changes

    # rows hold the steps at the end of their iteration: phase 1 starts after iteration 1 (2 x 2,048 steps)
    curve = pd.DataFrame({"env_steps": [2048, 4096, 6144, 8192, 10240], "phase": [0, 0, 1, 1, 2]})
    assert phase_changes(curve) == [4096.0, 8192.0]
    assert phase_changes(curve.drop(columns="phase")) == []
    assert phase_changes(curve.assign(phase=0)) == []


def test_aggregate_reports_evaluations_during_training_where_every_run_has_them(tmp_path):
    from decentral.evaluation.training_evaluations import evaluation_figures

    rng = np.random.default_rng(1)
    runs = {"full": [], "fragile": []}
    for seed in range(4):
        for variant in runs:
            returns = np.linspace(-100, 250, 10) + rng.normal(0, 5, 10)
            folder = write_run(tmp_path / variant / str(seed), returns)
            table = pd.read_csv(folder / "metrics.csv")
            evaluations = np.full(10, np.nan)
            evaluations[[4, 9]] = [300.0 + seed, 290.0 + seed] if variant == "full" else [300.0 + seed, -100.0]
            table["eval_return"], table["eval_falls"] = evaluations, np.where(np.isnan(evaluations), np.nan, 0)
            table.to_csv(folder / "metrics.csv", index=False)
            runs[variant].append(RunRef(variant, seed, folder, 10))
    figures = evaluation_figures(pd.read_csv(runs["fragile"][0].run_dir / "metrics.csv"), 250.0)
    assert figures["best_eval_return"] == 300.0 and figures["best_eval_steps"] == 500
    assert figures["final_eval_return"] == -100.0 and figures["eval_steps_to_threshold"] == 500
    tables = aggregate(runs, threshold=250.0, out=tmp_path / "out")
    variants = tables["variants"].set_index("variant")
    assert variants.loc["fragile", "best_eval_return_mean"] == pytest.approx(301.5)
    assert variants.loc["fragile", "final_eval_return_mean"] == pytest.approx(-100.0)
    comparisons = tables["comparisons"].set_index("figure")
    assert comparisons.loc["final_eval_return", "p_value"] < 1e-4
    assert comparisons.loc["best_eval_return", "difference"] == pytest.approx(0.0)
    md = (tmp_path / "out" / "ablation.md").read_text()
    assert "evaluation return of best.pt" in md and "evaluation return at the end" in md and "(4/4)" in md
    # A run without evaluations (older runs) leaves the evaluation figures out of every table.
    without = {"full": runs["full"][:2], "plain": [RunRef("plain", s, write_run(tmp_path / "p" / str(s),
                                                                                 np.linspace(0, 1, 10)), 10)
                                                   for s in range(2)]}
    assert "best_eval_return" not in aggregate(without, 250.0, tmp_path / "out2")["comparisons"]["figure"].tolist()
