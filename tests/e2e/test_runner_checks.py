"""The runner owns its algorithm (no rsl_rl OnPolicyRunner entry points) and stops on non-finite values."""

from __future__ import annotations

import math

import pytest
import torch

from decentral.config import load_config
from decentral.errors import UserError
from decentral.runners.train_runner import DecentralRunner

TINY = ["env.num_envs=4", "ppo.num_steps_per_env=16", "ppo.num_mini_batches=2", "run.progress=false"]


@pytest.fixture(scope="module")
def runner():
    return DecentralRunner(load_config(None, TINY), run_dir=None)


def test_no_inherited_entry_points_bypass_the_runner(runner):
    for name in ("learn", "save", "load", "logger", "export_policy_to_jit"):
        assert not hasattr(runner, name), name


def test_a_non_finite_loss_stops_training_naming_the_iteration(runner):
    with pytest.raises(UserError, match=r"diverged at iteration 7: non-finite loss `value`"):
        runner._check_finite(7, {"value": math.nan, "surrogate": 0.1})
    runner._check_finite(7, {"value": 1.0})  # finite: no error


def test_a_non_finite_parameter_stops_training(runner):
    param = next(runner.alg.actor.parameters())
    saved = param.detach().clone()
    with torch.no_grad():
        param.view(-1)[0] = math.inf
    try:
        with pytest.raises(UserError, match=r"iteration 3: non-finite actor parameter"):
            runner._check_finite(3, {"value": 1.0})
    finally:
        with torch.no_grad():
            param.copy_(saved)
