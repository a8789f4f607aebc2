"""One flattening of a config (`decentral.assembly.run_identity`): the checkpoint identity check and `--resume`'s
list of changed keys compare configs the same way."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from decentral.assembly.run_identity import changed_keys, flat_config, plain_value
from decentral.config import load_config
from decentral.runners import resume

DEFAULT = Path(__file__).resolve().parents[1] / "configs" / "default.yaml"


def test_resume_and_the_identity_check_share_one_flattening():
    assert resume.flat_items.__doc__ and "flat_config" in resume.flat_items.__doc__
    config = load_config(DEFAULT)
    flat = resume.flat_items(config)
    assert flat == flat_config(dataclasses.asdict(config)) and "run.seed" in flat
    other = load_config(DEFAULT, ["run.seed=7", "run.iterations=3"])
    assert resume.changed_keys(config, other) == ["run.iterations", "run.seed"]  # in config order
    assert resume.changed_keys(config, config) == []


def test_tuples_equal_lists_and_nan_equals_nan():
    old = {"env": {"hips": (1, 2), "noise": float("nan")}, "run": {"seed": 0}}
    assert changed_keys(old, {"env": {"hips": [1, 2], "noise": float("nan")}, "run": {"seed": 0}}) == []
    assert changed_keys(old, {"env": {"hips": [1, 3], "noise": float("nan")}, "run": {"seed": 0}}) == ["env.hips"]
    assert changed_keys(old, {"env": {"hips": (1, 2), "noise": 0.1}}) == ["env.noise", "run.seed"]  # run.seed lacking
    assert plain_value({"a": (1, float("nan"))}) == {"a": [1, "nan"]}
