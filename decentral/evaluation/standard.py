"""The standard evaluation: how a controller is measured for a table, the README or a comparison.

100 deterministic episodes on a held-out block of terrain seeds, reported the way Gymnasium and rl-baselines3-zoo
report BipedalWalker-v3: the mean return over the episodes with its 95% t-interval, the fall rate with its 95%
Wilson interval, the share of episodes that reach 300, and **solved** as Gymnasium registers it
(`reward_threshold=300`: a mean return of at least 300 over 100 consecutive episodes).

The seed blocks (which seeds are used for what, and why the standard block is held out) are in
`decentral.config.seed_blocks`.
"""

from __future__ import annotations

import math

import numpy as np

from decentral.statistics import mean_ci
from decentral.config.seed_blocks import STANDARD_EPISODES

#: BipedalWalker-v3's `reward_threshold` (gymnasium's registration).
SOLVED_RETURN = 300.0


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95% Wilson score interval of a proportion `successes / n` (Wilson 1927); (NaN, NaN) for n = 0.

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n successes: 0 falls in
    10 episodes gives [0, 0.278]."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def standard_figures(returns, falls: int) -> dict:
    """The standard report's figures for episodes with these native returns and this many falls.

    A non-finite return (NaN, inf: a broken episode) leaves the interval undefined and the run never solved, with
    `non_finite_returns` counting them (`standard_line` says so), rather than a verdict on the other episodes."""
    returns = np.asarray(returns, dtype=np.float64)
    n = len(returns)
    non_finite = int((~np.isfinite(returns)).sum())
    if non_finite:  # no mean, no interval and never solved: `mean_ci` would drop the NaNs and judge the others
        mean = low = high = math.nan
    else:
        interval = mean_ci(returns)  # the Student-t interval of the ablation tables
        mean, low, high = interval.mean, interval.low, interval.high
    fall_low, fall_high = wilson_interval(int(falls), n)
    return {
        "return_ci95": [round(low, 2), round(high, 2)],
        "return_ci95_kind": "95% Student-t interval of the mean return over episodes",
        "fall_rate": falls / n if n else math.nan,
        "fall_rate_ci95": [round(fall_low, 4), round(fall_high, 4)],
        "fall_rate_ci95_kind": "95% Wilson score interval",
        "share_300": float(np.mean(returns >= SOLVED_RETURN)) if n else math.nan,
        "solved": bool(n >= STANDARD_EPISODES and math.isfinite(mean) and mean >= SOLVED_RETURN),
        **({"non_finite_returns": non_finite} if non_finite else {}),
        "solved_kind": (f"Gymnasium's BipedalWalker-v3 reward_threshold: a mean return >= {SOLVED_RETURN:.0f} over "
                        f">= {STANDARD_EPISODES} episodes"),
    }


def standard_line(summary: dict) -> str:
    """`return 275.8 [262.1, 289.5] (95% t), falls 11/100 = 11.0% [6.3%, 18.8%] (95% Wilson), >= 300: 26%,
    solved: no` for a summary with the figures of `standard_figures`."""
    n = summary["episodes"]
    low, high = summary["return_ci95"]
    fall_low, fall_high = summary["fall_rate_ci95"]
    bad = summary.get("non_finite_returns", 0)
    if summary["solved"]:
        solved = "yes"
    elif bad:
        solved = f"no ({bad} of {n} returns are not finite numbers: the mean is undefined)"
    elif n < STANDARD_EPISODES:
        solved = f"no ({n} episodes; solved needs a mean >= {SOLVED_RETURN:.0f} over {STANDARD_EPISODES})"
    else:
        solved = f"no (mean < {SOLVED_RETURN:.0f})"
    interval = "" if math.isnan(low) else f" [{low:.1f}, {high:.1f}] (95% t)"
    return (f"return {summary['mean_return']:.1f}{interval}, falls {summary['falls']}/{n} = "
            f"{100 * summary['fall_rate']:.1f}% [{100 * fall_low:.1f}%, {100 * fall_high:.1f}%] (95% Wilson), "
            f">= {SOLVED_RETURN:.0f}: {100 * summary['share_300']:.0f}%, solved: {solved}")
