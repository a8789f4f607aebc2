"""ONNX export of a run's deterministic policy (`exported/policy.onnx`), runnable with onnxruntime.

Graph interface (the batch size B is free):

- decentral and `mlp_per_joint` controllers: inputs `obs` (B, sum of the agents' observation sizes: the
  agent observations concatenated in agent order, `obs_dims` in the metadata) and `hidden` (B, H);
  outputs `actions` (B, 4, agent order) and `hidden_out` (B, H). Feed `hidden_out` back as the next step's
  `hidden`; a new episode starts from the networks' initial state (zeros for `brain.hidden_init: zeros`,
  the default; N(0, 1) per node for `normal`). `mlp_per_joint` has no state: `hidden` is (B, 1), passed through.
- `mlp` baseline (rsl_rl's own model): input `obs` (B, 24, the full gym observation), output `actions` (B, 4).

`actions` are the Gaussian means (the deterministic policy), not clipped: BipedalWalker clips them to
[-1, 1]. The observation normalisers are inside the graph, so `obs` is the raw environment observation.
The model's `metadata_props` record the controller kind, agents, observation sizes, hidden size and
hidden init, and the observation layout (`observation_layout`): which entries of gymnasium's 24-dim BipedalWalker
observation each agent reads, in order, and whether and how the reference phase is appended (entries 24, 25 =
sin, cos of 2 pi phase, phase = (step mod cycle_length) / cycle_length, step 0 at reset), so a client in plain
gymnasium can build `obs` without this package.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import warnings
from pathlib import Path

import torch

from decentral.controller.spec import BrainRNNControllerSpec, ControllerSpec
from decentral.io import atomic_path

RECURRENT_INPUTS = ("obs", "hidden")
RECURRENT_OUTPUTS = ("actions", "hidden_out")
OPSET = 18
_BATCH = 2  # dummy batch > 1, so that the exporter keeps the batch dimension symbolic


def observation_layout(spec, cycle_length: int) -> dict:
    """How the exported `obs` is built from gymnasium's observation, for `metadata_props["observation_layout"]`:
    per agent the gym observation entries it reads, in order (24, 25: the phase's sin and cos), for the `mlp`
    baseline the state's entries, and the phase's definition."""
    return {
        "gym_observation": "gymnasium BipedalWalker-v3 observation (24 entries: hull, joints, contacts, lidar)",
        "agent_entries": {agent: [int(i) for i in idx] for agent, idx in spec.obs_indices.items()},
        "state_entries": list(range(spec.state_dim)),
        "phase_in_obs": bool(spec.include_phase_in_obs), "phase_in_state": bool(spec.include_phase_in_state),
        "phase_entries": {"24": "sin(2 pi phase)", "25": "cos(2 pi phase)",
                          **({"26": "sin(2 pi (phase + leg_phase_offset))", "27": "cos(2 pi (phase + leg_phase_offset))"}
                             if spec.leg_phase_offset else {})},
        "leg_phase_offset": float(spec.leg_phase_offset),
        "phase": f"(step mod {int(cycle_length)}) / {int(cycle_length)}, step = steps since reset (0 at reset)",
        "cycle_length": int(cycle_length),
    }


def export_policy_onnx(actor: torch.nn.Module, controller: str, controller_spec: ControllerSpec | None,
                       target: Path, layout: dict | None = None) -> Path:
    """Write the deterministic policy of `actor` (the run's rsl_rl actor) to `target` as ONNX.

    `controller` is the run's `brain.controller`; `controller_spec` its spec (None for the `mlp` baseline);
    `layout` the run's `observation_layout`, stored in the metadata.
    """
    if controller_spec is None:  # rsl_rl's MLPModel brings its own ONNX wrapper: obs -> actions
        module = actor.as_onnx()
        inputs = tuple(torch.zeros(_BATCH, *x.shape[1:]) for x in module.get_dummy_inputs())
        input_names, output_names = list(module.input_names), list(module.output_names)
        metadata = {"controller": controller, "obs_dims": [int(inputs[0].shape[1])], "hidden_size": 0}
    else:
        module = actor.as_jit()  # (obs, hidden) -> (actions, hidden), the same module TorchScript traces
        inputs = tuple(torch.zeros(_BATCH, *x.shape[1:]) for x in module.get_dummy_inputs())
        input_names, output_names = list(RECURRENT_INPUTS), list(RECURRENT_OUTPUTS)
        # every network shares brain.hidden_init
        networks = controller_spec.networks if isinstance(controller_spec, BrainRNNControllerSpec) else [{}]
        metadata = {"controller": controller, "agents": list(controller_spec.agents),
                    "obs_dims": list(module.obs_dims), "hidden_size": int(inputs[1].shape[1]),
                    "hidden_init": networks[0].get("hidden_init", "zeros")}
    module.eval()
    dynamic = {name: {0: "batch"} for name in input_names + output_names}
    with torch.no_grad(), _quiet_exporter():
        program = torch.onnx.export(module, inputs, None, input_names=input_names, output_names=output_names,
                                    dynamic_axes=dynamic, opset_version=OPSET, dynamo=True, verbose=False)
    model = program.model_proto
    metadata.update(inputs=input_names, outputs=output_names)
    if layout is not None:
        metadata["observation_layout"] = layout
    for key, value in metadata.items():
        prop = model.metadata_props.add()
        prop.key, prop.value = key, value if isinstance(value, str) else json.dumps(value)
    import onnx

    with atomic_path(target) as tmp:
        onnx.save_model(model, str(tmp))  # one self-contained file (the weights are small)
    return target


@contextlib.contextmanager
def _quiet_exporter():
    """The exporter reports every stage and a few harmless notices; a training run should not print them."""
    loggers = [logging.getLogger(name) for name in ("torch.onnx", "torch.export", "onnx_ir", "onnxscript")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)
