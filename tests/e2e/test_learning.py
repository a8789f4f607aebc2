"""Learning checks: the decentral controller's return improves clearly over the untrained policy.

The CI-sized check trains the default controller for 12k env steps (24 iterations) on the report's imitation
task (its best weights: imitation 0.8, goal 0.2, no native reward; dense per-joint terms, so learning shows
within a few dozen iterations) and compares the per-agent shaped returns of the first episodes (the untrained
policy) with those of the last 8 iterations: measured 33 -> 99 (x3.0, x2.5 at 20 iterations, x3.6 at 40)
where x1.3 is asked. The slow check (`--runslow`) trains the default config on
BipedalWalker's own reward for 1M steps and requires the mean return to climb at least 100 above the falling
untrained policy's (about -110); at 400k steps single seeds still ranged from -100 to +12 in our runs.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from decentral.config import load_config
from decentral.training import training_runner

SHAPED = ["shaped_return.hip_0", "shaped_return.knee_0", "shaped_return.hip_1", "shaped_return.knee_1"]


def train(tmp_path, overrides: list[str]) -> pd.DataFrame:
    config = load_config("configs/default.yaml", ["run.progress=false", "run.export=false", *overrides])
    runner = training_runner(config, tmp_path)
    runner.train(config.run.iterations)
    return pd.read_csv(tmp_path / "metrics.csv")


def test_imitation_return_improves_over_the_untrained_policy(tmp_path):
    metrics = train(tmp_path, [
        "env.num_envs=16", "ppo.num_steps_per_env=32", "ppo.num_mini_batches=4", "env.max_cycles=200",
        "run.iterations=24", "run.seed=0", "reward.native=0.0", "reward.imitation=0.8", "reward.goal=0.2",
        "schedule.phases=[{start_iteration: 0, learn: [all]}]",
    ])
    per_episode = metrics[SHAPED].mean(axis=1)  # mean over agents of the episodes finished in each iteration
    untrained = np.nanmean(per_episode[:3])
    trained = np.nanmean(per_episode[-8:])
    assert trained > 1.3 * untrained, f"shaped return {untrained:.1f} (untrained) -> {trained:.1f} (trained)"


@pytest.mark.slow
def test_native_return_improves_clearly(tmp_path):
    metrics = train(tmp_path, ["run.iterations=500", "run.seed=0"])  # 1M env steps, ~10 minutes on 2 cores
    untrained = metrics["mean_return"].iloc[0]
    final = metrics["mean_return"].iloc[-1]
    assert final > untrained + 100.0, f"mean return {untrained:.1f} -> {final:.1f}"
