"""The registries that config values name an entry of (`brain.controller: mlp`, `brain.init: dale`, ...).

Each registry is a dict filled by the module that owns its entries (the controller registry, the init schemes,
the coordination variants); this module only knows which module that is. Config validation and the docs read
the names through `registered_names` / `registered_entry`, which import the owner on first use, so
`decentral.config` imports nothing above itself (the owners import torch, which `decentral --help` must not
load) and an entry registered anywhere is valid in a config at once.

    CONTROLLERS = registry("brain.controller")   # in the owner module
    CONTROLLERS.register("my_controller", entry)
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from typing import Any

#: config key -> the module whose import fills its registry.
OWNERS = {
    "brain.controller": "decentral.controller.registry",
    "brain.coordination": "decentral.controller.coordination_variants",
    "brain.init": "decentral.brain.init",
    "brain.hidden_init": "decentral.brain.brain_rnn",
    "brain.activation": "decentral.brain.core",
    "brain.coloring": "decentral.brain.layering",
}


class Registry(dict):
    """Name -> entry for one config key; `register` refuses a name given twice."""

    def __init__(self, key: str) -> None:
        super().__init__()
        self.key = key

    def register(self, name: str, entry: Any = None) -> Any:
        if name in self:
            raise ValueError(f"{self.key} {name!r} registered twice")
        self[name] = entry
        return entry

    def register_names(self, names: Iterable[str]) -> None:
        """For registries whose entries are plain names (an activation, a colouring strategy)."""
        for name in names:
            self.register(name)


_REGISTRIES = {key: Registry(key) for key in OWNERS}


def registry(key: str) -> Registry:
    """The registry of config key `key` (for its owner module to fill)."""
    return _REGISTRIES[key]


def _loaded(key: str) -> Registry:
    importlib.import_module(OWNERS[key])  # fills the registry on first import; a no-op afterwards
    return _REGISTRIES[key]


def registered_names(key: str) -> tuple[str, ...]:
    """The names config key `key` accepts, in registration order."""
    return tuple(_loaded(key))


def registered_entry(key: str, name: str) -> Any:
    """The entry registered as `name` for `key` (KeyError when there is none)."""
    return _loaded(key)[name]
