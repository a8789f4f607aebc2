"""The controllers `brain.controller` can name: one registry entry each, with its spec class and its builder.

A new controller is three things: a spec (a `ControllerSpec` subclass with `kind`, `actor_class` and a
`from_config(config, obs_dims)` classmethod), its actor model, and one line here:

    register_controller("my_controller", MyControllerSpec)

Checkpoints are decoded through the entries' spec classes (`controller_spec_from_dict`), config validation
reads the names through `decentral.registries`, and the runner calls `build`. A builder returning `None`
means rsl_rl's own single-agent MLP actor-critic (the baseline, which has no spec).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from decentral.config import Config
from decentral.controller.spec import BrainRNNControllerSpec, ControllerSpec, JointMLPControllerSpec
from decentral.registries import registry

ControllerBuilder = Callable[[Config, dict[str, int]], ControllerSpec | None]


@dataclass(frozen=True)
class Controller:
    """One `brain.controller` value: how it is built, the spec class its checkpoints hold, and whether it is one
    agent on the whole observation."""

    name: str
    build: ControllerBuilder
    spec: type[ControllerSpec] | None = None
    """The spec class of this controller's `kind` (None: the single-agent baseline, which has no spec)."""
    single_agent: bool = False
    """One agent on the whole observation (`mlp`): no per-joint schedule applies to it."""
    ignored_env_keys: tuple[str, ...] = ()
    """`env.*` keys this controller does not read (`mlp` reads the whole gym observation, so the per-agent split
    keys do nothing for it): config validation refuses any of them set to other than its default, instead of
    writing it into config.yaml and ignoring it."""


CONTROLLERS: dict[str, Controller] = registry("brain.controller")


def register_controller(name: str, spec: type[ControllerSpec] | None, *, build: ControllerBuilder | None = None,
                        single_agent: bool = False, ignored_env_keys: tuple[str, ...] = ()) -> Controller:
    """Register controller `name`; `build(config, obs_dims per agent)` defaults to `spec.from_config`."""
    if spec is not None and spec.kind != name:
        raise ValueError(f"controller {name!r}: its spec {spec.__name__} has kind {spec.kind!r}; they must match "
                         f"(checkpoints store the kind)")
    if build is None:
        build = getattr(spec, "from_config", None)
        if build is None:
            raise ValueError(f"controller {name!r} needs a spec with a `from_config` classmethod or a `build` function")
    from decentral.config.schema import EnvConfig

    unknown = [key for key in ignored_env_keys if key not in EnvConfig.__dataclass_fields__]
    if unknown:
        raise ValueError(f"controller {name!r}: ignored_env_keys names no env key: {', '.join(unknown)}")
    return CONTROLLERS.register(name, Controller(name, build, spec, single_agent, tuple(ignored_env_keys)))


def is_single_agent(name: str) -> bool:
    """Whether controller `name` is one agent on the whole observation (no per-joint schedule, no spec)."""
    return CONTROLLERS[name].single_agent


def _decentral(config: Config, obs_dims: dict[str, int]) -> ControllerSpec:
    """One BrainRNN per joint agent on its connectome subgraph, plus the coordination network."""
    from decentral.controller.build import build_controller_spec, load_wiring

    return build_controller_spec(config.brain, load_wiring(config.connectome), list(obs_dims), obs_dims)


def _mlp_per_joint(config: Config, obs_dims: dict[str, int]) -> ControllerSpec:
    """One MLP per joint agent, sized like that joint's BrainRNN (the connectome ablation)."""
    from decentral.controller.mlp_per_joint import mlp_per_joint_spec

    return mlp_per_joint_spec(config, obs_dims)


register_controller("decentral", BrainRNNControllerSpec, build=_decentral)
register_controller("mlp_per_joint", JointMLPControllerSpec, build=_mlp_per_joint)
# rsl_rl's own MLP: its actor reads the critic's `state` (the whole gym observation, lidar included, plus the phase
# with `env.include_phase_in_state`), never the per-agent observations these keys shape.
register_controller("mlp", None, build=lambda config, obs_dims: None, single_agent=True,
                    ignored_env_keys=("neighbourhood_k", "lidar", "include_phase_in_obs", "leg_phase_offset"))
