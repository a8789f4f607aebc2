"""The standard evaluation never calls a run with a non-finite return solved, and says why."""

from __future__ import annotations

import math

from decentral.evaluation.standard import standard_figures, standard_line


def test_a_nan_return_is_never_solved_and_the_line_says_why():
    returns = [400.0] * 99 + [float("nan")]
    figures = standard_figures(returns, 0)
    assert figures["solved"] is False and figures["non_finite_returns"] == 1
    assert all(math.isnan(v) for v in figures["return_ci95"])
    summary = {"episodes": 100, "mean_return": float("nan"), "falls": 0, **figures}
    assert "solved: no (1 of 100 returns are not finite numbers: the mean is undefined)" in standard_line(summary)
    # The same episodes with a number there are solved, and carry no count of non-finite returns.
    good = standard_figures([400.0] * 100, 0)
    assert good["solved"] is True and "non_finite_returns" not in good
    assert standard_figures([400.0] * 99 + [float("inf")], 0)["solved"] is False
