"""The controllers `brain.controller` can name: each is one function from a config to its `ControllerSpec`.

Adding a controller is one function here (plus its spec dataclass in `spec.py` and its actor model); config
validation reads `CONTROLLERS`' keys. `None` means rsl_rl's own single-agent MLP actor-critic (the baseline).
"""

from __future__ import annotations

from collections.abc import Callable

from decentral.config import Config
from decentral.controller.spec import ControllerSpec

ControllerBuilder = Callable[[Config, dict[str, int]], ControllerSpec | None]
CONTROLLERS: dict[str, ControllerBuilder] = {}


def controller(name: str):
    """Register a controller builder `(config, obs_dims per agent) -> ControllerSpec | None` under `name`."""
    def register(fn: ControllerBuilder) -> ControllerBuilder:
        CONTROLLERS[name] = fn
        return fn
    return register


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


@controller("mlp")
def mlp_baseline(config: Config, obs_dims: dict[str, int]) -> None:
    """rsl_rl's own MLP actor-critic on the whole observation: no per-agent spec."""
    return None


#: Controllers that are one agent on the whole observation: no per-joint schedule applies to them.
SINGLE_AGENT_CONTROLLERS = ("mlp",)
