"""The project's statistics, from scipy.stats: t intervals, Welch's test, a permutation test, and the number of
seeds a two-sample t-test needs to detect a measured difference.

One low module (numpy and scipy only) for every layer that reports a mean with an interval: the standard
evaluation and the robustness suite (`decentral.evaluation`), the ablation tables (`decentral.ablation`) and the
study scripts (`benchmarks/`). Every function takes plain sequences of values (per seed, per run or per episode)
and ignores NaNs; a caller whose NaN would be a silently dropped run checks its cells first
(`decentral.evaluation.study_runs` does for a study's table).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

CONFIDENCE = 0.95


def _scipy_stats():
    """scipy.stats, imported on first use: it takes 0.5-4 s to import, and `decentral train` loads this module
    (through the standard evaluation) on every run, most of which never compute an interval."""
    from scipy import stats

    return stats


def _clean(values) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    return x[~np.isnan(x)]


@dataclass(frozen=True)
class Interval:
    mean: float
    low: float
    high: float
    n: int


def mean_ci(values, confidence: float = CONFIDENCE) -> Interval:
    """Mean and its Student-t confidence interval (NaN bounds for fewer than 2 values)."""
    stats = _scipy_stats()
    x = _clean(values)
    if len(x) == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(x.mean())
    if len(x) < 2:
        return Interval(mean, math.nan, math.nan, len(x))
    sem = float(stats.sem(x))
    if sem == 0.0:
        return Interval(mean, mean, mean, len(x))
    low, high = stats.t.interval(confidence, len(x) - 1, loc=mean, scale=sem)
    return Interval(mean, float(low), float(high), len(x))


def mean_ci_band(values) -> tuple[np.ndarray, np.ndarray]:
    """Per column of `values` (seeds x points): the 95% t-interval's low and high, NaN where a seed has no value."""
    values = np.asarray(values, dtype=float)
    low, high = np.full(values.shape[1], np.nan), np.full(values.shape[1], np.nan)
    for j, column in enumerate(values.T):
        if not np.isnan(column).any():
            interval = mean_ci(column)
            low[j], high[j] = interval.low, interval.high
    return low, high


@dataclass(frozen=True)
class Comparison:
    """`variant - reference`: difference in mean, its interval, a p-value and the test that gave it."""

    difference: float
    low: float
    high: float
    p_value: float
    test: str
    seeds_for_power: float  # per group, for 80% power at alpha 0.05; inf if no difference was measured


def welch(variant, reference, confidence: float = CONFIDENCE) -> tuple[float, float, float, float]:
    """Difference in mean (variant - reference), Welch-Satterthwaite t interval and two-sided p-value."""
    stats = _scipy_stats()
    a, b = _clean(variant), _clean(reference)
    difference = float(a.mean() - b.mean()) if len(a) and len(b) else math.nan
    if len(a) < 2 or len(b) < 2:
        return difference, math.nan, math.nan, math.nan
    if a.var(ddof=1) == 0 and b.var(ddof=1) == 0:  # no spread at all: the difference is exact
        return difference, difference, difference, 1.0 if difference == 0 else 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = stats.ttest_ind(a, b, equal_var=False)
        interval = result.confidence_interval(confidence)
    return difference, float(interval.low), float(interval.high), float(result.pvalue)


#: A permutation test's resamples are evaluated this many values at a time (resamples x values per batch): scipy
#: otherwise builds every resample at once, 20,000 x 10,000 runs taking ~5 GB.
PERMUTATION_BATCH_VALUES = 2_000_000


def permutation_p(variant, reference, n_resamples: int = 20_000, seed: int = 0) -> float:
    """Two-sided permutation test of the difference in mean; exact (every relabelling) when the groups
    have at most `n_resamples` relabellings (5 vs 5 seeds: 252), else `n_resamples` relabellings drawn with
    the generator seeded by `seed` (the same p for the same values). Memory stays bounded whatever the group
    sizes: the resamples are evaluated in batches of `PERMUTATION_BATCH_VALUES` values."""
    stats = _scipy_stats()
    a, b = _clean(variant), _clean(reference)
    if len(a) == 0 or len(b) == 0:
        return math.nan
    if np.all(np.concatenate([a, b]) == a[0]):
        return 1.0  # every value tied: no relabelling changes anything

    def difference(x, y, axis):
        return np.mean(x, axis=axis) - np.mean(y, axis=axis)

    batch = max(1, PERMUTATION_BATCH_VALUES // (len(a) + len(b)))
    result = stats.permutation_test((a, b), difference, permutation_type="independent", vectorized=True,
                                    alternative="two-sided", n_resamples=n_resamples, random_state=seed,
                                    batch=batch)
    return float(result.pvalue)


def t_test_power(effect_size: float, n: int, alpha: float = 0.05) -> float:
    """Power of a two-sided two-sample t-test with n per group at standardised effect size d."""
    stats = _scipy_stats()
    df = 2 * n - 2
    critical = stats.t.ppf(1 - alpha / 2, df)
    noncentrality = effect_size * math.sqrt(n / 2)
    return float(stats.nct.sf(critical, df, noncentrality) + stats.nct.cdf(-critical, df, noncentrality))


def seeds_for_power(variant, reference, power: float = 0.8, alpha: float = 0.05, limit: int = 100_000) -> float:
    """Seeds per group a two-sample t-test needs to detect the measured difference in mean with the
    measured spread (pooled standard deviation): the smallest n with power >= `power`.

    inf when the measured difference is 0 or cannot be estimated, or more than `limit` would be needed.
    """
    a, b = _clean(variant), _clean(reference)
    if len(a) < 2 or len(b) < 2:
        return math.inf
    spread = math.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2)
    difference = abs(a.mean() - b.mean())
    if difference == 0:
        return math.inf
    if spread == 0:
        return 2.0
    d = difference / spread
    high = 2  # power grows with n: double until it is reached, then bisect for the smallest such n
    while t_test_power(d, high, alpha) < power:
        if high >= limit:
            return math.inf
        high = min(2 * high, limit)
    low = max(2, high // 2)
    while low < high:
        mid = (low + high) // 2
        if t_test_power(d, mid, alpha) >= power:
            high = mid
        else:
            low = mid + 1
    return float(low)


def compare(variant, reference, test: str = "welch") -> Comparison:
    """Welch's interval for the difference; the p-value from Welch's t-test or a permutation test."""
    difference, low, high, p_welch = welch(variant, reference)
    p = p_welch if test == "welch" else permutation_p(variant, reference)
    return Comparison(difference, low, high, p, test, seeds_for_power(variant, reference))
