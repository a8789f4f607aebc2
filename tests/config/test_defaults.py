"""One source of defaults: the config dataclasses. default.yaml, BrainRNN and the docs' config page agree with them."""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect
from pathlib import Path

from decentral.brain import BrainRNN
from decentral.config import BrainConfig, Config, describe_config, load_config

REPO = Path(__file__).resolve().parents[2]


def test_the_main_run_config_is_the_dataclass_defaults():
    assert dataclasses.asdict(load_config(REPO / "configs" / "default.yaml")) == dataclasses.asdict(Config())
    assert dataclasses.asdict(load_config(None)) == dataclasses.asdict(Config())


def test_brainrnn_keyword_defaults_agree_with_the_brain_config():
    signature = inspect.signature(BrainRNN.__init__).parameters
    brain = BrainConfig()
    for name in ("init", "hidden_init", "activation", "p_in", "motor_last", "coloring"):
        assert signature[name].default == getattr(brain, name), name


def test_the_docs_config_table_is_generated_from_the_dataclasses():
    """docs/reference/config.md holds the generator's marker, and the build puts describe_config() there."""
    spec = importlib.util.spec_from_file_location("docs_hooks", REPO / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    source = (REPO / "docs" / "reference" / "config.md").read_text()
    assert "<!-- generated: config -->" in source
    page = hooks.expand_markers(source, "reference/config.md")
    assert describe_config() in page and "<!-- generated:" not in page
