"""One source of defaults: the config dataclasses. default.yaml, BrainRNN and the README agree with them."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

from decentral.brain import BrainRNN
from decentral.config import BrainConfig, Config, describe_config, load_config
from decentral.config_table import README, readme_table

REPO = Path(__file__).resolve().parents[1]


def test_the_main_run_config_is_the_dataclass_defaults():
    assert dataclasses.asdict(load_config(REPO / "configs" / "default.yaml")) == dataclasses.asdict(Config())
    assert dataclasses.asdict(load_config(None)) == dataclasses.asdict(Config())


def test_brainrnn_keyword_defaults_agree_with_the_brain_config():
    signature = inspect.signature(BrainRNN.__init__).parameters
    brain = BrainConfig()
    for name in ("init", "hidden_init", "activation", "p_in", "motor_last", "coloring"):
        assert signature[name].default == getattr(brain, name), name


def test_the_readme_config_table_is_generated_from_the_dataclasses():
    assert readme_table(README.read_text()) == describe_config(), (
        "README config table is out of date: run `python -m decentral.config_table`")
