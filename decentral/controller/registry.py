"""The controllers `brain.controller` can name: each is one registered function from a config to its spec.

Adding a controller is one function here (plus its spec dataclass in `spec.py` and its actor model); config
validation reads the registry's names through `decentral.registries`. A builder returning `None` means rsl_rl's
own single-agent MLP actor-critic (the baseline).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from decentral.config import Config
from decentral.controller.spec import ControllerSpec
from decentral.registries import registry

ControllerBuilder = Callable[[Config, dict[str, int]], ControllerSpec | None]


@dataclass(frozen=True)
class Controller:
    """One `brain.controller` value: how it is built, and whether it is one agent on the whole observation."""

    name: str
    build: ControllerBuilder
    single_agent: bool = False
    """One agent on the whole observation (`mlp`): no per-joint schedule applies to it."""


CONTROLLERS: dict[str, Controller] = registry("brain.controller")


def controller(name: str, *, single_agent: bool = False):
    """Register a controller builder `(config, obs_dims per agent) -> ControllerSpec | None` under `name`."""
    def register(fn: ControllerBuilder) -> ControllerBuilder:
        CONTROLLERS.register(name, Controller(name, fn, single_agent))
        return fn
    return register


def is_single_agent(name: str) -> bool:
    """Whether controller `name` is one agent on the whole observation (no per-joint schedule, no spec)."""
    return CONTROLLERS[name].single_agent


@controller("decentral")
def decentral_controller(config: Config, obs_dims: dict[str, int]) -> ControllerSpec:
    """One BrainRNN per joint agent on its connectome subgraph, plus the coordination network."""
    from decentral.controller.build import build_controller_spec, load_wiring

    return build_controller_spec(config.brain, load_wiring(config.connectome), list(obs_dims), obs_dims)


@controller("mlp_per_joint")
def mlp_per_joint_controller(config: Config, obs_dims: dict[str, int]) -> ControllerSpec:
    """One MLP per joint agent, sized like that joint's BrainRNN (the connectome ablation)."""
    from decentral.controller.mlp_per_joint import mlp_per_joint_spec

    return mlp_per_joint_spec(config, obs_dims)


@controller("mlp", single_agent=True)
def mlp_baseline(config: Config, obs_dims: dict[str, int]) -> None:
    """rsl_rl's own MLP actor-critic on the whole observation: no per-agent spec."""
    return None
