"""Reading a config: YAML files (bounded in size, depth, values and alias expansion, no duplicate keys), `--set
section.key=value` overrides parsed with the field's type, validation, and the resolved config written back.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path
from typing import Any

import yaml

from decentral.config.conversion import build_dataclass, merge_mappings, quote
from decentral.config.schema import Config
from decentral.config.validation import validate
from decentral.errors import UserError
from decentral.schedule_phases import resolve_phase_starts


def config_to_dict(config: Config) -> dict:
    return dataclasses.asdict(config)


def config_from_dict(data: dict, source: str = "<dict>") -> Config:
    """Validate a plain mapping (as read from YAML) into a `Config`; missing keys take defaults."""
    if not isinstance(data, dict):
        raise UserError(f"{source} must hold a mapping of sections, got {type(data).__name__}")
    config = build_dataclass(Config, data, "", source)
    validate(config, source)
    return config


class UniqueKeyLoader(yaml.SafeLoader):
    """`yaml.SafeLoader` that refuses a key given twice in one mapping (PyYAML silently keeps the last)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            first_line: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *anchor` may legitimately repeat keys
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    continue  # the base class reports unhashable keys
                if key in first_line:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key `{key}` (first given at line {first_line[key]})",
                        key_node.start_mark)
                first_line[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)


    # Bounded input: PyYAML's composer recurses once per nesting level (50,000 `[` end in a RecursionError),
    # and aliases let a few lines stand for billions of nodes ("billion laughs") that every later walk over the
    # data (validation, an error message's repr) would expand.
    # The values are counted as they are composed, so that a long flat list stops at the limit instead of being
    # composed whole first (a 4 MB list took 45 s and 1.5 GB); aliases are expanded in the count at the end.
    def compose_node(self, parent, index):
        depth = getattr(self, "_depth", 0) + 1
        if depth > MAX_YAML_DEPTH:
            raise yaml.composer.ComposerError(None, None, f"nested deeper than {MAX_YAML_DEPTH} levels",
                                              self.peek_event().start_mark)
        if self.check_event(yaml.AliasEvent):
            self._aliases = True
        self._composed = getattr(self, "_composed", 0) + 1
        if self._composed > MAX_YAML_NODES:
            raise yaml.composer.ComposerError(None, None, f"it holds more than {MAX_YAML_NODES:,} values (a config "
                                              f"has a few hundred)", self.peek_event().start_mark)
        self._depth = depth
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth = depth - 1

    def compose_document(self):
        node = super().compose_document()
        if node is not None and _expanded_nodes(node, {}) > MAX_YAML_NODES:
            what = (f"its aliases expand to more than {MAX_YAML_NODES:,} values" if getattr(self, "_aliases", False)
                    else f"it holds more than {MAX_YAML_NODES:,} values (a config has a few hundred)")
            raise yaml.composer.ComposerError(None, None, what, node.start_mark)
        return node


MAX_YAML_DEPTH = 64
MAX_YAML_NODES = 100_000
MAX_YAML_BYTES = 1 << 20
"""A config file (or a `--set` value) is refused above this size (1 MiB) before it is parsed: the shipped configs
are a few KB, and PyYAML's pure-Python parser takes seconds per MB."""


def _expanded_nodes(node, sizes: dict) -> float:
    """Values in `node` with every alias expanded, counted without expanding (shared nodes counted once each
    time they are used; a recursive alias counts as infinite)."""
    key = id(node)
    if key in sizes:
        return sizes[key]
    sizes[key] = math.inf  # while counting its children: a node reached from itself is recursive
    total = 1.0
    if isinstance(node, yaml.SequenceNode):
        for child in node.value:
            total += _expanded_nodes(child, sizes)
            if total > MAX_YAML_NODES:
                break
    elif isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            total += _expanded_nodes(key_node, sizes) + _expanded_nodes(value_node, sizes)
            if total > MAX_YAML_NODES:
                break
    sizes[key] = total
    return total


UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, UniqueKeyLoader.construct_mapping)


class YamlSizeError(yaml.YAMLError):
    """YAML text above `MAX_YAML_BYTES`, refused before it is parsed."""


def parse_yaml(text: str) -> Any:
    """`yaml.safe_load` that also rejects duplicate keys, text above `MAX_YAML_BYTES` and an integer too long
    for Python to read (raises `yaml.YAMLError`)."""
    if len(text) > MAX_YAML_BYTES:
        raise YamlSizeError(f"it is {len(text):,} characters, above the limit of {MAX_YAML_BYTES:,} (1 MiB)")
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except ValueError as error:  # int() of a number with more digits than sys.get_int_max_str_digits()
        raise yaml.YAMLError(" ".join(str(error).split())[:200]) from None


def read_yaml(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise UserError(f"config file {path} not found")
    try:
        with path.open("rb") as file:  # at most one byte past the limit, whatever the file claims to hold
            raw = file.read(MAX_YAML_BYTES + 1)
    except OSError as error:
        raise UserError(f"config file {path} cannot be read: {error.strerror}") from None
    if len(raw) > MAX_YAML_BYTES:
        raise UserError(f"config file {path} is larger than the limit of {MAX_YAML_BYTES:,} bytes (1 MiB) for a "
                        f"YAML file; a config holds a few KB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise UserError(f"config file {path} is not UTF-8 text (byte 0x{raw[error.start]:02x} at offset "
                        f"{error.start}); save it as UTF-8") from None
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise UserError(f"{path} is not valid YAML{where}: {getattr(error, 'problem', None) or error}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise UserError(f"{path} must hold a mapping (`key: value` lines), got a YAML {type(data).__name__}")
    return data


def parse_override(text: str) -> tuple[list[str], Any]:
    """`section.key=value` -> (["section", "key"], YAML-parsed value)."""
    if "=" not in text:
        raise UserError(f"--set expects section.key=value, got {quote(text)}")
    key, raw = text.split("=", 1)
    parts = key.strip().split(".")
    if len(parts) < 2 or not all(parts):
        raise UserError(f"--set expects section.key=value, got {quote(text)}")
    if len(raw) > MAX_YAML_BYTES:
        raise UserError(f"--set {parts[0]}.{'.'.join(parts[1:])}: the value is {len(raw):,} characters, above the "
                        f"limit of {MAX_YAML_BYTES:,} (1 MiB)")
    try:
        value = parse_yaml(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    return parts, value


def _coerce_override(parts: list[str], value: Any) -> Any:
    """YAML reads `--set run.name=123` as an int; give str fields their string back."""
    cls: Any = Config
    for part in parts:
        if not dataclasses.is_dataclass(cls):
            return value
        hints = typing.get_type_hints(cls)
        if part not in hints:
            return value
        cls = hints[part]
    if cls is str and not isinstance(value, str):
        return str(value)
    return value


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> Config:
    """Load `path` (or the defaults when None), apply `--set` overrides, validate everything."""
    data = read_yaml(path) if path is not None else {}
    source = str(path) if path is not None else "the default config"
    return config_with_overrides(data, source, overrides)


def config_with_overrides(data: dict, source: str, overrides: list[str] | None = None) -> Config:
    """Validate mapping `data` (read from `source`) with `--set` overrides applied on top."""
    if not isinstance(data, dict):
        raise UserError(f"{source} must hold a mapping of sections, got {type(data).__name__}")
    for text in overrides or []:
        parts, value = parse_override(text)
        value = _coerce_override(parts, value)
        nested: Any = value
        for part in reversed(parts):
            nested = {part: nested}
        data = merge_mappings(data, nested)
        source_note = f"{source} (with --set {text if len(text) <= 120 else text[:117] + '...'})"
        build_dataclass(Config, data, "", source_note)  # fail early, naming the override
    return config_from_dict(data, source)


def to_yaml(config: Config) -> str:
    return yaml.safe_dump(config_to_dict(config), sort_keys=False, default_flow_style=None)


def save_config(config: Config, path: str | Path) -> None:
    """Write the resolved config atomically (a run folder's `config.yaml`)."""
    from decentral.io import atomic_write_text

    steps = config.env.num_envs * config.ppo.num_steps_per_env
    starts = resolve_phase_starts(config.schedule.phases, steps, config.run.iterations, str(path))
    phases = ", ".join(f"phase {i} at iteration {start} (env step {start * steps:,})"
                       for i, start in enumerate(starts))
    atomic_write_text(path, "# Fully resolved decentral config: `decentral train --config` this file "
                            f"reproduces the run.\n# Schedule: {phases}.\n" + to_yaml(config))
