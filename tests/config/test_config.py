"""The config loader: round trip, overrides, unknown keys with a suggestion, wrong types, missing files."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from decentral.config import Config, config_from_dict, load_config, save_config, to_yaml
from decentral.errors import UserError

REPO = Path(__file__).resolve().parents[2]


def test_defaults_round_trip_through_yaml(tmp_path):
    config = load_config(None, ["ppo.learning_rate=0.001", "schedule.frozen_action=zero"])
    path = tmp_path / "config.yaml"
    save_config(config, path)
    assert load_config(path) == config
    assert config_from_dict(yaml.safe_load(to_yaml(config))) == config


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "configs").glob("*.yaml") if not p.name.startswith("ablation")))
def test_shipped_configs_load(name):
    assert isinstance(load_config(REPO / "configs" / name), Config)


def test_override_is_parsed_with_the_field_type():
    config = load_config(None, ["ppo.learning_rate=1e-3", "env.num_envs=8", "env.lidar=true", "run.name=123",
                                "connectome.leg_neuropils={0: LegNpT2_L, 1: LegNpT2_R}"])
    assert config.ppo.learning_rate == pytest.approx(1e-3) and isinstance(config.ppo.learning_rate, float)
    assert config.env.num_envs == 8 and config.env.lidar is True
    assert config.run.name == "123"
    assert config.connectome.leg_neuropils == {0: "LegNpT2_L", 1: "LegNpT2_R"}


def test_override_wins_over_file(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("ppo:\n  gamma: 0.9\nenv:\n  num_envs: 8\n")
    config = load_config(path, ["ppo.gamma=0.5"])
    assert config.ppo.gamma == 0.5 and config.env.num_envs == 8


def test_unknown_key_names_file_path_and_suggestion(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("ppo:\n  lerning_rate: 0.001\n")
    with pytest.raises(UserError) as info:
        load_config(path)
    assert str(info.value) == f"unknown key `ppo.lerning_rate` in {path}; did you mean `ppo.learning_rate`?"


def test_unknown_section_and_unknown_override():
    with pytest.raises(UserError, match=r"unknown key `rewards` in .*did you mean `reward`\?"):
        config_from_dict({"rewards": {}}, "x.yaml")
    with pytest.raises(UserError, match=r"unknown key `ppo.gama`.*did you mean `ppo.gamma`\?"):
        load_config(None, ["ppo.gama=0.9"])


def test_wrong_type_names_key_expected_type_and_value(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("env:\n  num_envs: sixteen\n")
    with pytest.raises(UserError) as info:
        load_config(path)
    message = str(info.value)
    assert "`env.num_envs`" in message and "expects int" in message and "'sixteen'" in message and str(path) in message
    from decentral.brain.init import INIT_SCHEMES  # the names come from the registry, not a copy

    expected = " | ".join(map(repr, INIT_SCHEMES))
    with pytest.raises(UserError, match=re.escape(f"`brain.init` expects {expected}, got 'foo'")):
        load_config(None, ["brain.init=foo"])
    with pytest.raises(UserError, match=r"`env.lidar` expects bool, got 3"):
        load_config(None, ["env.lidar=3"])


def test_nested_schedule_keys_are_checked():
    with pytest.raises(UserError, match=r"unknown key `schedule.phases\[0\].lern`.*did you mean `schedule.phases\[0\].learn`"):
        load_config(None, ["schedule.phases=[{start_iteration: 0, lern: [hip]}]"])
    with pytest.raises(UserError, match=r"schedule.phases\[0\].weights.knee.natve.*did you mean `native`"):
        load_config(None, ["schedule.phases=[{start_iteration: 0, weights: {knee: {natve: 1.0}}}]"])
    with pytest.raises(UserError, match=r"must start with a phase at start_iteration 0"):
        load_config(None, ["schedule.phases=[{start_iteration: 5}]"])


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(UserError, match=r"config file .*nope.yaml not found"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("ppo: [unclosed\n")
    with pytest.raises(UserError, match=r"bad.yaml is not valid YAML at line"):
        load_config(bad)


def test_malformed_override():
    with pytest.raises(UserError, match=r"--set expects section.key=value"):
        load_config(None, ["learning_rate"])


def test_the_docs_config_page_documents_every_config_key():
    """docs/reference/config.md, as the docs build generates it (docs/hooks.py), names every key."""
    import dataclasses
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_hooks", REPO / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    page = hooks.expand_markers((REPO / "docs" / "reference" / "config.md").read_text(), "reference/config.md")
    def keys(prefix, values):
        for f in dataclasses.fields(values):
            value = getattr(values, f.name)
            if dataclasses.is_dataclass(value):  # a nested section (env.body): its keys, not its name
                yield from keys(f"{prefix}.{f.name}", value)
            else:
                yield f"{prefix}.{f.name}"

    documented = [key for section in dataclasses.fields(Config) for key in keys(section.name, getattr(Config(), section.name))]
    assert "env.body.length_scale" in documented
    for key in documented:
        assert f"`{key}`" in page, f"docs/reference/config.md lacks {key}"
