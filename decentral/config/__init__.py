"""Typed, validated configuration: YAML files under `configs/` -> nested dataclasses.

One dataclass per concern (`connectome`, `brain`, `env`, `reward`, `schedule`, `ppo`, `run`). Loading
checks every key and every value against the dataclass fields, so a misspelt key or a wrong type fails
at start-up with a message naming the file, the full key path and what was expected, instead of being
silently ignored hours into a run. `--set section.key=value` overrides are parsed with the field's type.
The fully resolved config is written into each run folder (`to_yaml`), and loading that file alone
reproduces the run.

One module per job, all importable from here: `schema` (the dataclasses), `conversion` (plain data -> the
dataclasses, by type), `validation` (ranges, limits, registered names, checks across fields), `loading`
(YAML reading with its limits, `--set` overrides, saving) and `describe` (the docs' configuration table).
None imports anything above the config layer (`decentral.registries` and `decentral.schedule_phases` are
below it).
"""

from decentral.config.conversion import QUOTE_MAX_CHARS, quote, type_name
from decentral.config.describe import describe_config
from decentral.config.loading import (MAX_YAML_DEPTH, MAX_YAML_NODES, UniqueKeyLoader, config_from_dict,
                                      config_to_dict, config_with_overrides, load_config, parse_override,
                                      parse_yaml, read_yaml, save_config, to_yaml)
from decentral.config.schema import (BrainConfig, Config, ConnectomeConfig, EnvConfig, PhaseConfig, PPOConfig,
                                     RewardConfig, RunConfig, ScheduleConfig)
from decentral.config.validation import (MAX_BATCH, MAX_LAYER_SIZE, MAX_LAYERS, MAX_PHASES, RANGES,
                                         REGISTERED_NAMES, UPPER_LIMITS, check_folder_name, check_ranges,
                                         check_registered_names, check_schedule_fits_controller, validate)

__all__ = [
    "BrainConfig", "Config", "ConnectomeConfig", "EnvConfig", "PPOConfig", "PhaseConfig", "RewardConfig",
    "RunConfig", "ScheduleConfig",
    "QUOTE_MAX_CHARS", "quote", "type_name",
    "MAX_YAML_DEPTH", "MAX_YAML_NODES", "UniqueKeyLoader", "config_from_dict", "config_to_dict",
    "config_with_overrides", "load_config", "parse_override", "parse_yaml", "read_yaml", "save_config", "to_yaml",
    "MAX_BATCH", "MAX_LAYERS", "MAX_LAYER_SIZE", "MAX_PHASES", "RANGES", "REGISTERED_NAMES", "UPPER_LIMITS",
    "check_folder_name", "check_ranges", "check_registered_names", "check_schedule_fits_controller", "validate",
    "describe_config",
]
