"""Spec of the `mlp_per_joint` ablation: per-joint MLPs sized like the joints' BrainRNNs."""

from __future__ import annotations

import dataclasses
import math

from decentral.config import Config
from decentral.controller.spec import JointMLPControllerSpec


def brainrnn_trainable_parameters(wiring: dict) -> int:
    """Trainable parameters of one BrainRNN, counting only real (edge) weights, not masked-out entries."""
    from decentral.brain import BrainRNN

    net = BrainRNN.from_wiring(wiring)
    # BrainRNN stores one weight per edge (no dense masked matrix), so numel counts exactly the trainable values.
    return sum(p.numel() for p in net.parameters() if p.requires_grad)


def mlp_parameters(n_in: int, hidden: list[int], n_out: int = 1) -> int:
    sizes = [n_in, *hidden, n_out]
    return sum(a * b + b for a, b in zip(sizes, sizes[1:]))


def two_layer_width(n_in: int, budget: int) -> int:
    """Width h of an (n_in -> h -> h -> 1) MLP whose parameter count h^2 + (n_in + 3) h + 1 is closest to budget."""
    h = (-(n_in + 3) + math.sqrt((n_in + 3) ** 2 + 4 * max(budget - 1, 0))) / 2
    candidates = [max(1, math.floor(h)), max(1, math.ceil(h))]
    return min(candidates, key=lambda w: abs(mlp_parameters(n_in, [w, w]) - budget))


def mlp_per_joint_spec(config: Config, obs_dims: dict[str, int]) -> JointMLPControllerSpec:
    from decentral.controller import build_controller_spec, load_wiring

    brain = dataclasses.replace(config.brain, controller="decentral", coordination="none")
    reference = build_controller_spec(brain, load_wiring(config.connectome), list(obs_dims), obs_dims)
    hidden, budgets = {}, {}
    for agent, wiring in zip(reference.agents, reference.networks):
        budgets[agent] = brainrnn_trainable_parameters(wiring)
        width = two_layer_width(obs_dims[agent], budgets[agent])
        hidden[agent] = [width, width]
    return JointMLPControllerSpec(agents=list(obs_dims), hidden_dims=hidden, parameter_budget=budgets,
                                  activation=config.brain.activation)
